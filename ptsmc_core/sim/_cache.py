"""Drop a module's numba cache when the kernels it compiles in from other modules changed.

numba keys a cached function on its own source file only, but a kernel that calls kernels of
other modules caches their code too: after an edit there, the cache would silently keep the old
code (and the fused loop could differ from the Python-driven one it must equal). Each compiled
module here calls :func:`drop_stale_cache` with the files it compiles in, before first use.
"""
from __future__ import annotations

import hashlib
import os
from pathlib import Path


def _cache_dirs(module_file: Path) -> list[Path]:
    dirs = [module_file.parent / "__pycache__"]
    user = os.environ.get("NUMBA_CACHE_DIR")
    if user:
        dirs.append(Path(user))
    return dirs


def drop_stale_cache(module_file: str, *dependencies: str, root: Path | None = None) -> None:
    """Remove ``module_file``'s numba cache files when the sources of ``dependencies`` (paths
    relative to ``root``, default the package root ``ptsmc_core/``) differ from those it was
    cached with."""
    module = Path(module_file).resolve()
    root = Path(__file__).resolve().parents[1] if root is None else Path(root)
    digest = hashlib.sha256(b"".join((root / dep).read_bytes() for dep in dependencies)).hexdigest()
    for directory in _cache_dirs(module):
        stamp = directory / f"{module.stem}.deps"
        try:
            if stamp.read_text() == digest:
                continue
        except OSError:
            pass
        if not directory.is_dir():
            continue
        for cached in directory.rglob(f"{module.stem}.*.nb[ic]"):
            try:
                cached.unlink()
            except OSError:
                pass
        try:
            stamp.write_text(digest)
        except OSError:
            pass
