"""Matplotlib helpers shared by the reproductions (headless Agg backend)."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def new_figure(rows: int = 1, cols: int = 1, *, sharex: bool = False, height: float = 2.6, width: float = 7.0):
    fig, axes = plt.subplots(rows, cols, sharex=sharex, figsize=(width, height * rows), squeeze=False)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    flat = list(axes.flat)
    return (fig, flat[0]) if len(flat) == 1 else (fig, flat)


def save(fig, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
