"""Shared fixtures. Importing this file (pytest does, before any test module) keeps every ROS 2
process of the run on this machine and in a domain of its own: ``ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST`` and a ``ROS_DOMAIN_ID`` claimed for this pytest process (see ``support/domain.py``),
both in ``os.environ`` before rclpy is imported, so node processes started by the tests inherit them.
The graph daemons that ``ptsmc`` verbs start on demand live in a private ``PTSMC_DAEMON_DIR``; the
session's teardown stops every one of them.
"""
from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest

from support.domain import claim_domain_id

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = str(claim_domain_id())
os.environ["PTSMC_DAEMON_DIR"] = tempfile.mkdtemp(prefix="ptsmcd-")  # short: a socket path has <= 107 bytes
atexit.register(shutil.rmtree, os.environ["PTSMC_DAEMON_DIR"], True)


@pytest.fixture(scope="session", autouse=True)
def _no_daemon_left() -> Iterator[None]:
    """Stop the graph daemons the run's ``ptsmc`` calls started (and fail if one will not stop)."""
    yield
    from support.daemons import stop_all

    stop_all(Path(os.environ["PTSMC_DAEMON_DIR"]))


@pytest.fixture
def probe() -> Iterator[Probe]:  # noqa: F821 - support.ros imports rclpy: loaded on first use
    """A probe node in this process, on the run's domain (see ``support.ros.Probe``)."""
    from support.ros import Probe

    p = Probe()
    try:
        yield p
    finally:
        p.close()
