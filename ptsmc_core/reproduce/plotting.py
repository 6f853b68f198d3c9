"""Matplotlib helpers shared by the reproductions and the demo (headless Agg backend)."""
from __future__ import annotations

from pathlib import Path

import matplotlib


def _pyplot():
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def new_figure(rows: int = 1, cols: int = 1, *, sharex: bool = False, height: float = 2.6, width: float = 7.0):
    fig, axes = _pyplot().subplots(rows, cols, sharex=sharex, figsize=(width, height * rows), squeeze=False)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    flat = list(axes.flat)
    return (fig, flat[0]) if len(flat) == 1 else (fig, flat)


def tc_line(ax, tc: float | None) -> None:
    """A vertical line at the predefined time Tc = Tc1 + Tc2 (nothing when ``tc`` is None)."""
    if tc is not None:
        ax.axvline(tc, color="k", ls=":", lw=0.9, label=f"Tc1+Tc2 = {tc:g} s")


def save(fig, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    _pyplot().close(fig)
    return path
