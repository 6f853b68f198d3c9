"""Graph daemons started by the tests live in a private directory (``PTSMC_DAEMON_DIR``, set by
``conftest.py``); :func:`stop_all` ends every one of them (the suite's teardown does)."""
from __future__ import annotations

import os
import shutil
import signal
import time
from pathlib import Path

from ptsmc_ros.cli.daemon.client import lock_holder
from ptsmc_ros.cli.daemon.location import Location


def running(directory: Path) -> dict[str, int]:
    """key -> pid of every daemon holding its lock in ``directory``."""
    pids = {lock.stem: lock_holder(Location(directory, lock.stem)) for lock in directory.glob('*.lock')}
    return {key: pid for key, pid in pids.items() if pid is not None}


def stop_all(directory: Path, remove: bool = True, timeout: float = 5.0) -> None:
    """SIGTERM (then SIGKILL) every daemon in ``directory``; remove the directory."""
    for signum in (signal.SIGTERM, signal.SIGKILL):
        for pid in running(directory).values():
            if pid > 0:
                try:
                    os.kill(pid, signum)
                except ProcessLookupError:
                    pass
        deadline = time.monotonic() + timeout
        while running(directory) and time.monotonic() < deadline:
            time.sleep(0.05)
    assert not running(directory), f'daemons left running in {directory}: {running(directory)}'
    if remove:
        shutil.rmtree(directory, ignore_errors=True)
