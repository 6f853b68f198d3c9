"""A private ``ROS_DOMAIN_ID`` per test process, safe against concurrent runs on one machine.

Each pytest process (each xdist worker, each concurrent suite) takes the lowest free id in
``DOMAIN_IDS`` by holding an exclusive ``flock`` on ``<tmp>/ptsmc-ros-domains/<id>.lock`` for
its lifetime; a crashed process releases its lock with its file descriptors. Node processes the
tests start inherit the id through the environment.
"""
from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

#: Fast DDS maps domain d to UDP ports 7400 + 250 d + ...: ids above ~100 reach the ephemeral range.
DOMAIN_IDS = range(1, 101)
_held: list[int] = []  # the open lock file descriptor (kept for the process's lifetime)


def claim_domain_id() -> int:
    """Claim a free domain id for this process (the same one on every call)."""
    if _held:
        return _held[1]
    directory = Path(tempfile.gettempdir()) / "ptsmc-ros-domains"
    directory.mkdir(exist_ok=True)
    for domain in DOMAIN_IDS:
        fd = os.open(directory / f"{domain}.lock", os.O_CREAT | os.O_RDWR, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        _held[:] = [fd, domain]
        return domain
    raise RuntimeError(f"no free ROS_DOMAIN_ID in {DOMAIN_IDS} (lock files in {directory})")
