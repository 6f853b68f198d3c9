"""The figure of ``ptsmc tune --plot``: Tc -> peak torque per joint against the limits, Tc -> settling."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from .sweep import Recommendation


def plot_tradeoff(rec: Recommendation, limit: np.ndarray, path: Path, title: str) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    total = np.array([p.total for p in rec.curve])
    tau = np.array([p.tau_max for p in rec.curve])
    settle = np.array([p.settling_time for p in rec.curve])
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7.5, 7), sharex=True)
    for j in range(tau.shape[1]):
        (line,) = ax1.loglog(total, tau[:, j], "o-", ms=3, label=f"joint {j + 1}")
        if np.isfinite(limit[j]):
            ax1.axhline(limit[j], color=line.get_color(), ls="--", lw=0.8)
        ax2.semilogx(total, np.where(np.isfinite(settle[:, j]), settle[:, j], np.nan), "o-", ms=3,
                     color=line.get_color(), label=f"joint {j + 1}")
    best = rec.best.total
    for ax in (ax1, ax2):
        ax.axvline(best, color="k", lw=0.8)
        ax.grid(True, which="both", alpha=0.3)
    ax2.loglog(total, total, "k:", lw=0.8, label="Tc1 + Tc2 (the guarantee)")
    ax1.set_ylabel("commanded peak |tau_i| (N m or N)\n(dashed: effort limits)")
    ax2.set_ylabel("settling time (s), |e_i| < tol")
    ax2.set_xlabel(f"Tc1 + Tc2 (s), split kept; recommended {best:.3g} s")
    ax1.set_title(title)
    ax1.legend(fontsize=8)
    ax2.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
