"""Shared fixtures. Importing this file (pytest does, before any test module) keeps every ROS 2
process of the run on this machine and in a domain of its own: ``ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST`` (applied as the nodes apply it: loopback and shared memory only) and a ``ROS_DOMAIN_ID``
claimed for this pytest process (see ``support/domain.py``), both in ``os.environ`` before rclpy is
imported, so node processes started by the tests inherit them.
"""
from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

from support.domain import claim_domain_id

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = str(claim_domain_id())
import ptsmc_ros  # noqa: E402,F401 - the loopback-only DDS profile, for this process too (as the nodes)


@pytest.fixture
def probe() -> Iterator[Probe]:  # noqa: F821 - support.ros imports rclpy: loaded on first use
    """A probe node in this process, on the run's domain (see ``support.ros.Probe``)."""
    from support.ros import Probe

    p = Probe()
    try:
        yield p
    finally:
        p.close()
