"""Examples 3-6 and the Section 5 comparison (Figures 5-23, Table 2) on the robot models.

Set-ups (paper Section 4-5, docs/models.md#setups):

* Example 3 (Figures 5-8): two-link arm, true plant TWO_LINK_TRUE, nominal TWO_LINK_NOMINAL,
  ExponentialReference, Example 3 disturbance, q(0) = (-1, 0), dq(0) = 0, Theorem 2 with
  EXAMPLE3_PARAMS (Tc1 = 1.2, Tc2 = 0.8, s0 = 0.02 on both terms), b0 = 9.5, b1 = 2.2, b2 = 2.8.
* Example 4 (Figures 9-13): the same with Theorem 3 (λ0 = λ1 = 0.3, λ2 = 0.1, b̂(0) = 0).
* Example 5 (Figure 14): Example 4 with the Example 5 disturbance.
* Example 6 (Figures 16-19): "RRP stand-in" A (SCARA-type; the paper's model of He et al. 2017
  is unavailable), q(0) = (1, 0, 0.8), sinusoid reference, Example 6 disturbance, Theorem 3 with
  Example 4's parameters. The paper gives no nominal model: the controller uses the stand-in with
  every mass x0.8 (RobotSpec mass_scale=0.8).
* Comparison (Figures 20-23, Table 2): Example 3's plant, reference and disturbance with q(0) =
  (-1, 0): proposed (Theorem 2), proposed_adaptive (Theorem 3), fixed_tsmc, nftsmc, sopsmc with
  Table 1's parameters.

Horizon: 5 s for every experiment (the figures' time axes are not in the extracted text; 5 s
covers every controller's settling, the slowest being NFTSMC at ~3 s, plus a 1 s steady-state
window after it). Fixed step 1e-4 s for control, plant (RK4) and log (the Example 3
disturbance has a 100 Hz term; docs/numerics.md#step-sizes). Metrics: :mod:`ptsmc_core.metrics`.
"""
from __future__ import annotations

import csv
import json
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from .. import metrics as M
from ..disturbances import example3_disturbance, example5_disturbance, example6_disturbance
from ..jsonable import jsonable
from ..paper import (
    CONTROLLERS,
    DT,
    EXAMPLE3_PARAMS,
    EXAMPLE6_NOMINAL_MASS_SCALE,
    NO_EFFORT_LIMIT,
    Q0_RRP,
    Q0_TWO_LINK,
    T_END,
)
from ..references import ExponentialReference, SinusoidReference
from ..robot_control.factory import make_controller
from ..robots import RobotSpec, robot_pair
from ..sim.loop import simulate_robot
from ..sim.run import RobotRun
from .plotting import new_figure, save, tc_line

RRP_TITLE = "RRP stand-in A (SCARA-type)"
COMPARISON_ORDER = ("proposed", "proposed_adaptive", "fixed_tsmc", "nftsmc", "sopsmc")

#: The paper's Table 2 (IAE and ECI are printed for joint 1 only).
PAPER_TABLE2: dict[str, list[dict[str, float | None]]] = {
    "proposed": [dict(ts=0.80, e_ss=5e-9, tau_max=499.0, iae=9.27e-6, eci=1.95e8),
                 dict(ts=0.99, e_ss=8e-9, tau_max=331.0, iae=None, eci=None)],
    "fixed_tsmc": [dict(ts=2.13, e_ss=5e-6, tau_max=463.0, iae=0.0278, eci=4.85e7),
                   dict(ts=2.15, e_ss=4e-6, tau_max=647.0, iae=None, eci=None)],
    "nftsmc": [dict(ts=2.87, e_ss=3e-7, tau_max=423.0, iae=0.0022, eci=4.20e7),
               dict(ts=3.10, e_ss=6e-8, tau_max=717.0, iae=None, eci=None)],
    "sopsmc": [dict(ts=0.72, e_ss=7e-5, tau_max=1.31e4, iae=0.3215, eci=5.07e9),
               dict(ts=0.81, e_ss=6e-5, tau_max=1.14e4, iae=None, eci=None)],
}
#: Which paper row each measured controller is compared with. The paper's "proposed" row is
#: matched by Theorem 2 (docs/metrics.md#table-2); the adaptive law is shown against the same row for reference.
PAPER_ROW = {"proposed": "proposed", "proposed_adaptive": "proposed", "fixed_tsmc": "fixed_tsmc",
             "nftsmc": "nftsmc", "sopsmc": "sopsmc"}
METRIC_KEYS = ("ts", "e_ss", "tau_max", "iae", "eci")
METRIC_HEAD = {"ts": "ts (s)", "e_ss": "e_ss (rad)", "tau_max": "tau_max (N m)", "iae": "IAE", "eci": "ECI"}


# ----------------------------------------------------------------------------- plumbing


class _Progress:
    """Adapts ``progress`` (None, a fraction callback, or a reproduce.progress.Progress) to
    per-run callbacks, mapping run fractions onto the whole experiment for plain callbacks."""

    def __init__(self, progress, n_runs: int) -> None:
        self.progress, self.n, self.i = progress, max(1, n_runs), 0

    def run(self, label: str) -> Callable[[float], None] | None:
        p, i, n = self.progress, self.i, self.n
        self.i += 1
        if p is None:
            return None
        if hasattr(p, "task"):
            return p.task(label, 1.0)
        return lambda f: p((i + f) / n)

    def done(self) -> None:
        if self.progress is not None and hasattr(self.progress, "done"):
            self.progress.done()


def _two_link():
    return robot_pair(RobotSpec("two_link"), RobotSpec("two_link_nominal"))


def _rrp():
    return robot_pair(RobotSpec("rrp_a"), RobotSpec("rrp_a", mass_scale=EXAMPLE6_NOMINAL_MASS_SCALE))


def _run(key: str, plant, nominal, reference, disturbance, q0, t_end, prog: _Progress, label: str,
         extra_meta: dict[str, Any]) -> RobotRun:
    kind, values = CONTROLLERS[key]
    values = {**values, **NO_EFFORT_LIMIT}  # as in the paper: no actuator limit
    ctrl = make_controller(kind, nominal, values)
    cb = prog.run(label)
    run = simulate_robot(
        plant, ctrl, reference, q0, None, t_end, disturbance=disturbance, dt_control=DT, progress=cb,
        metadata={"controller_values": values, "controller_key": key, **extra_meta},
    )
    prog.done()
    return run


def _record(run: RobotRun) -> dict[str, Any]:
    ctrl = run.metadata["controller"]
    rec: dict[str, Any] = {
        "label": ctrl["label"],
        "name": ctrl["name"],
        "joints": M.joint_metrics(run),
        "wall_time_s": run.metadata["wall_time_s"],
        "n_clamped_steps": run.metadata["n_clamped_steps"],
        "n_saturated_steps": run.metadata["n_saturated_steps"],
        "parameters": run.metadata["controller_values"],
    }
    for name, arr in run.estimates.items():
        rec.setdefault("final_estimates", {})[name] = arr[-1].tolist()
    return rec


def _result(name: str, runs: dict[str, RobotRun], out: Path, info: dict[str, Any],
            figures: list[Path]) -> dict[str, Any]:
    first = next(iter(runs.values()))
    logs = {}
    for key, run in runs.items():
        path = out / f"{name}_{key}.npz"
        run.save(path)
        logs[key] = str(path)
    result = {
        "experiment": name,
        "dt": DT,
        "t_end": float(first.t[-1]),
        **info,
        "controllers": {key: _record(run) for key, run in runs.items()},
        "definitions": dict(M.DEFINITIONS),
        "metric_settings": M.metric_settings(first.t),
        "logs": logs,
        "figures": [str(p) for p in figures],
        "versions": first.metadata["versions"],
    }
    (out / f"{name}.json").write_text(json.dumps(jsonable(result), indent=2))
    return result


# ----------------------------------------------------------------------------- figures

def _joint_units(run: RobotRun) -> list[tuple[str, str]]:
    """(position unit, effort unit) per joint, from the run's plant."""
    return [tuple(u) for u in run.metadata["plant"]["joint_units"]]


def _fig_tracking(run: RobotRun, what: str, title: str, path: Path, tc: float | None) -> Path:
    """Figures 5/6 style: q (or dq) and the reference per joint."""
    n = run.nv
    fig, axes = new_figure(n, sharex=True, height=2.2)
    axes = axes if isinstance(axes, list) else [axes]
    actual, desired = (run.q, run.q_d) if what == "q" else (run.dq, run.dq_d)
    sym = "q" if what == "q" else "dq"
    for j, ax in enumerate(axes):
        unit = _joint_units(run)[j][0] + ("" if what == "q" else "/s")
        ax.plot(run.t, desired[:, j], "r--", lw=1.2, label=f"{sym}_d{j + 1}")
        ax.plot(run.t, actual[:, j], "b-", lw=1.0, label=f"{sym}{j + 1}")
        tc_line(ax, tc)
        ax.set_ylabel(f"{sym}{j + 1} ({unit})")
        ax.legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title(title, fontsize=9)
    return save(fig, path)


def _fig_errors(run: RobotRun, title: str, path: Path, tc: float | None) -> Path:
    """Figure 7 style: e per joint (linear) and |e| on a log axis (the zoom)."""
    fig, (ax1, ax2) = new_figure(2, sharex=True, height=2.6)
    for j in range(run.nv):
        line, = ax1.plot(run.t, run.e[:, j], lw=1.0, label=f"joint {j + 1}")
        ax2.semilogy(run.t, np.maximum(np.abs(run.e[:, j]), 1e-14), lw=0.8, color=line.get_color(),
                     label=f"joint {j + 1}")
    for ax in (ax1, ax2):
        tc_line(ax, tc)
    ax2.axhline(M.TS_TOL, color="gray", ls="--", lw=0.8, label="1e-3 (ts threshold)")
    units = sorted({u for u, _ in _joint_units(run)})
    ax1.set_ylabel(f"e = q - q_d ({', '.join(units)})")
    ax2.set_ylabel("|e| (log)")
    ax2.set_xlabel("t (s)")
    ax1.legend(fontsize=7)
    ax2.legend(fontsize=7, ncol=2)
    ax1.set_title(title, fontsize=9)
    return save(fig, path)


def _fig_torques(run: RobotRun, title: str, path: Path, tc: float | None) -> Path:
    n = run.nv
    fig, axes = new_figure(n, sharex=True, height=2.2)
    axes = axes if isinstance(axes, list) else [axes]
    for j, ax in enumerate(axes):
        unit = _joint_units(run)[j][1]
        ax.plot(run.t, run.tau[:, j], lw=0.6, label=f"tau{j + 1}")
        tc_line(ax, tc)
        ax.set_ylabel(f"tau{j + 1} ({unit})")
        ax.legend(fontsize=7)
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title(title, fontsize=9)
    return save(fig, path)


def _fig_estimates(run: RobotRun, title: str, path: Path, tc: float | None) -> Path:
    names = [n for n in ("b0_hat", "b1_hat", "b2_hat") if n in run.estimates]
    fig, axes = new_figure(len(names), sharex=True, height=2.2)
    axes = axes if isinstance(axes, list) else [axes]
    for ax, name in zip(axes, names):
        for j in range(run.nv):
            ax.plot(run.t, run.estimates[name][:, j], lw=1.0, label=f"{name}_{j + 1}")
        tc_line(ax, tc)
        ax.set_ylabel(name)
        ax.legend(fontsize=7)
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title(title, fontsize=9)
    return save(fig, path)


def _fig_compare(runs: dict[str, RobotRun], what: str, title: str, path: Path, tc: float) -> Path:
    first = next(iter(runs.values()))
    n = first.nv
    fig, axes = new_figure(n, sharex=True, height=2.8)
    axes = axes if isinstance(axes, list) else [axes]
    for j, ax in enumerate(axes):
        if what == "q":
            ax.plot(first.t, first.q_d[:, j], "k--", lw=1.2, label="q_d")
        for rank, run in enumerate(runs.values()):
            label = run.metadata["controller"]["label"]
            z = 10 - rank  # the first (proposed) on top of the chattering baselines
            y = {"q": run.q, "e": run.e, "de": run.de, "tau": run.tau}[what][:, j]
            if what == "e":
                ax.semilogy(run.t, np.maximum(np.abs(y), 1e-14), lw=0.8, label=label, zorder=z)
            else:
                ax.plot(run.t, y, lw=0.7 if what == "tau" else 1.0, label=label, zorder=z)
        tc_line(ax, tc)
        ylab = {"q": f"q{j + 1} (rad)", "e": f"|e{j + 1}| (rad, log)", "de": f"de{j + 1} (rad/s)",
                "tau": f"tau{j + 1} (N m)"}[what]
        ax.set_ylabel(ylab)
        if what == "tau":
            ax.set_yscale("symlog", linthresh=100.0)
        if what == "de":
            ax.set_yscale("symlog", linthresh=0.1)
        if what == "e":
            ax.axhline(M.TS_TOL, color="gray", ls="--", lw=0.8)
    axes[0].legend(fontsize=6, ncol=2, framealpha=0.9).set_zorder(20)
    axes[-1].set_xlabel("t (s)")
    axes[0].set_title(title, fontsize=9)
    return save(fig, path)


# ----------------------------------------------------------------------------- experiments


def _single(name: str, out_dir, key: str, plant, nominal, reference, disturbance, q0, t_end, progress,
            figs: dict[str, str], info: dict[str, Any], plant_title: str) -> dict[str, Any]:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_end = T_END if t_end is None else float(t_end)
    prog = _Progress(progress, 1)
    run = _run(key, plant, nominal, reference, disturbance, q0, t_end, prog, f"{name} {key}",
               {"experiment": name, "reference": info["reference"], "disturbance": info["disturbance"]})
    label = run.metadata["controller"]["label"]
    tc = EXAMPLE3_PARAMS["Tc1"] + EXAMPLE3_PARAMS["Tc2"]
    figures = []
    for fig_key, fname in figs.items():
        title = f"{_figure_name(fname)}: {info['figure_titles'][fig_key]}\n{plant_title} - {label}"
        path = out / f"{fname}.png"
        if fig_key in ("q", "dq"):
            figures.append(_fig_tracking(run, fig_key, title, path, tc))
        elif fig_key == "e":
            figures.append(_fig_errors(run, title, path, tc))
        elif fig_key == "tau":
            figures.append(_fig_torques(run, title, path, tc))
        elif fig_key == "est":
            figures.append(_fig_estimates(run, title, path, tc))
    info = {k: v for k, v in info.items() if k != "figure_titles"}
    return _result(name, {key: run}, out, info, figures)


def _figure_name(fname: str) -> str:
    """"fig05_positions" -> "Figure 5"; "fig14b_torques" -> "Figure 14b (extra)"."""
    m = re.match(r"fig(\d+)([a-z]?)_", fname)
    if not m:
        return fname
    return f"Figure {int(m.group(1))}{m.group(2)}" + (" (extra)" if m.group(2) else "")


_TITLES = {"q": "displacement tracking", "dq": "velocity tracking", "e": "displacement tracking errors",
           "tau": "control torque", "est": "parameter estimates"}


def _two_link_info(disturbance_text: str) -> dict[str, Any]:
    return {
        "plant": "two_link (TWO_LINK_TRUE: m1 = 0.5, m2 = 1.5, I1 = I2 = 5)",
        "nominal": "two_link_nominal (TWO_LINK_NOMINAL: m1 = 0.6, m2 = 0.8, I1 = I2 = 6)",
        "reference": "q_d1 = 1.25 - 7/5 e^-t + 7/20 e^-4t, q_d2 = 1.25 + e^-t - 1/4 e^-4t",
        "disturbance": disturbance_text,
        "q0": list(Q0_TWO_LINK),
        "dq0": [0.0, 0.0],
        "notes": list(_NOTES),
        "figure_titles": _TITLES,
    }


_NOTES = (
    f"horizon {T_END:g} s (assumed: the figures' time axes are not in the extracted text; it covers the slowest "
    "controller's settling, ~3 s, plus the 1 s steady-state window)",
    f"fixed step {DT:g} s for control (zero-order hold), plant (RK4) and log",
    "boundary layer s0 = 0.02 on both sig(s, 2 beta2 q2 - 3) and k sign(s) (docs/equations.md#boundary-layer)",
)
_EX3_DIST = "tau_d = (2 sin t + 0.5 sin 200 pi t, cos 2t + 0.5 sin 200 pi t)"
_EX5_DIST = "tau_d = (10t, 10t) for t < 0.5 s, then (5 sin 20 pi t, 5 cos 20 pi t)"
_EX6_DIST = "tau_d = (sin 10t + 1, 2 cos 10t + 0.5, 2 sin 10t + 1)"
_TWO_LINK_TITLE = "two-link arm"


def run_example3(out_dir, *, t_end: float | None = None, progress=None) -> dict[str, Any]:
    """Example 3, Figures 5-8: Theorem 2 on the two-link arm."""
    plant, nominal = _two_link()
    return _single("example3", out_dir, "proposed", plant, nominal, ExponentialReference(), example3_disturbance(),
                   Q0_TWO_LINK, t_end, progress,
                   {"q": "fig05_positions", "dq": "fig06_velocities", "e": "fig07_errors", "tau": "fig08_torques"},
                   _two_link_info(_EX3_DIST), _TWO_LINK_TITLE)


def run_example4(out_dir, *, t_end: float | None = None, progress=None) -> dict[str, Any]:
    """Example 4, Figures 9-13: Theorem 3 (adaptive) on the two-link arm."""
    plant, nominal = _two_link()
    return _single("example4", out_dir, "proposed_adaptive", plant, nominal, ExponentialReference(),
                   example3_disturbance(), Q0_TWO_LINK, t_end, progress,
                   {"q": "fig09_positions", "dq": "fig10_velocities", "e": "fig11_errors", "tau": "fig12_torques",
                    "est": "fig13_estimates"},
                   _two_link_info(_EX3_DIST), _TWO_LINK_TITLE)


def run_example5(out_dir, *, t_end: float | None = None, progress=None) -> dict[str, Any]:
    """Example 5, Figure 14: Theorem 3 under the ramp-then-sine disturbance (the torque and
    estimate plots are extra, named fig14b/fig14c)."""
    plant, nominal = _two_link()
    return _single("example5", out_dir, "proposed_adaptive", plant, nominal, ExponentialReference(),
                   example5_disturbance(), Q0_TWO_LINK, t_end, progress,
                   {"e": "fig14_errors", "tau": "fig14b_torques", "est": "fig14c_estimates"},
                   _two_link_info(_EX5_DIST), _TWO_LINK_TITLE)


def run_example6(out_dir, *, t_end: float | None = None, progress=None) -> dict[str, Any]:
    """Example 6, Figures 16-19: Theorem 3 on the RRP stand-in A (nominal: masses x0.8)."""
    plant, nominal = _rrp()
    info = {
        "plant": f"rrp_a: {RRP_TITLE}, l1 = 0.3, l2 = 0.4, m1 = m2 = 2, m3 = 1 (a stand-in: the M, C, G of He, "
                 "Huang, Ge 2017 used by the paper are unavailable)",
        "nominal": f"rrp_a with every mass x{EXAMPLE6_NOMINAL_MASS_SCALE} (RobotSpec mass_scale = "
                   f"{EXAMPLE6_NOMINAL_MASS_SCALE}); the paper gives no nominal model for Example 6 (assumption)",
        "reference": "q_d = (1.4 sin 2t, 1.4 cos 2t, sin 2t)",
        "disturbance": _EX6_DIST,
        "q0": list(Q0_RRP),
        "dq0": [0.0, 0.0, 0.0],
        "notes": list(_NOTES) + [
            "RRP stand-in A (SCARA-type, the default): joints 1-2 revolute about vertical z, joint 3 a vertical slider",
            f"nominal model assumed: the true stand-in with masses x{EXAMPLE6_NOMINAL_MASS_SCALE}",
        ],
        "figure_titles": _TITLES,
    }
    title = f"RRP stand-in (A, SCARA-type; nominal masses x{EXAMPLE6_NOMINAL_MASS_SCALE})"
    return _single("example6", out_dir, "proposed_adaptive", plant, nominal, SinusoidReference(),
                   example6_disturbance(), Q0_RRP, t_end, progress,
                   {"q": "fig16_positions", "dq": "fig17_velocities", "e": "fig18_errors", "tau": "fig19_torques",
                    "est": "fig19b_estimates"},
                   info, title)


def run_comparison(out_dir, *, t_end: float | None = None, progress=None) -> dict[str, Any]:
    """Section 5: Figures 20-23 and Table 2 (measured vs paper)."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    t_end = T_END if t_end is None else float(t_end)
    plant, nominal = _two_link()
    info = {k: v for k, v in _two_link_info(_EX3_DIST).items() if k != "figure_titles"}
    prog = _Progress(progress, len(COMPARISON_ORDER))
    runs = {}
    for key in COMPARISON_ORDER:
        runs[key] = _run(key, plant, nominal, ExponentialReference(), example3_disturbance(), Q0_TWO_LINK, t_end,
                         prog, f"comparison {key}", {"experiment": "comparison", "reference": info["reference"],
                                                     "disturbance": info["disturbance"]})
    tc = EXAMPLE3_PARAMS["Tc1"] + EXAMPLE3_PARAMS["Tc2"]
    sub = f"\n{_TWO_LINK_TITLE}, Example 3 set-up, q(0) = (-1, 0), Table 1 gains"
    figures = [
        _fig_compare(runs, "q", f"Figure 20: displacement tracking{sub}", out / "fig20_positions.png", tc),
        _fig_compare(runs, "e", f"Figure 21: displacement tracking errors{sub}", out / "fig21_errors.png", tc),
        _fig_compare(runs, "de", f"Figure 22: velocity tracking errors{sub}", out / "fig22_velocity_errors.png", tc),
        _fig_compare(runs, "tau", f"Figure 23: control torque{sub}", out / "fig23_torques.png", tc),
    ]
    result = _result("comparison", runs, out, info, figures)
    result["notes"] = list(result.get("notes", [])) + [
        "the paper's 'proposed' row is compared with both Theorem 2 (proposed) and Theorem 3 (proposed_adaptive)",
        "Fixed TSMC and SOPSMC are reconstructions (docs/equations.md#robot-baselines): their labels say so",
    ]
    result["paper_table2"] = PAPER_TABLE2
    result["paper_row"] = PAPER_ROW
    result["table2"] = table2_rows(result)
    result["table2_markdown"] = table2_markdown(result)
    (out / "table2.md").write_text(result["table2_markdown"] + "\n")
    write_table2_csv(result, out / "table2.csv")
    (out / "table2.json").write_text(json.dumps(jsonable(result["table2"]), indent=2))
    (out / "comparison.json").write_text(json.dumps(jsonable(result), indent=2))
    result["tables"] = [str(out / "table2.md"), str(out / "table2.csv"), str(out / "table2.json")]
    return result


# ----------------------------------------------------------------------------- Table 2


def _deviation(measured: float | None, paper: float | None) -> float | None:
    if measured is None or paper is None or paper == 0.0:
        return None
    return (measured - paper) / abs(paper)


def table2_rows(result: dict[str, Any]) -> list[dict[str, Any]]:
    """Long-format Table 2: one row per controller, joint and metric, with the paper's value
    (None where the paper prints none) and the relative deviation (measured - paper)/|paper|."""
    rows = []
    for key, rec in result["controllers"].items():
        paper_key = PAPER_ROW.get(key)
        paper = PAPER_TABLE2.get(paper_key) if paper_key else None
        for j, joint in enumerate(rec["joints"]):
            for metric in METRIC_KEYS:
                measured = joint[metric]
                p = paper[j][metric] if paper and j < len(paper) else None
                rows.append({
                    "controller": key, "label": rec["label"], "paper_row": paper_key, "joint": j + 1,
                    "metric": metric, "measured": measured, "paper": p, "rel_deviation": _deviation(measured, p),
                })
    return rows


def _fmt(x: float | None, metric: str) -> str:
    if x is None:
        return "—"
    if metric == "ts":
        return f"{x:.3f}"
    if metric == "tau_max":
        return f"{x:.4g}"
    return f"{x:.3g}"


def table2_markdown(result: dict[str, Any]) -> str:
    """Table 2 as Markdown: per controller and joint, each metric as "measured / paper (dev)".

    "—": not settled (ts) or not printed by the paper (IAE and ECI of joint 2). The adaptive
    law is compared with the paper's "proposed" row.
    """
    rows = table2_rows(result)
    cells: dict[tuple[str, int], dict[str, str]] = {}
    labels: dict[str, str] = {}
    for r in rows:
        labels[r["controller"]] = r["label"]
        cell = _fmt(r["measured"], r["metric"]) if r["measured"] is not None else (
            "not settled" if r["metric"] == "ts" else "—")
        if r["paper"] is not None:
            dev = r["rel_deviation"]
            cell += f" / {_fmt(r['paper'], r['metric'])}" + (f" ({dev * 100:+.0f}%)" if dev is not None else "")
        cells.setdefault((r["controller"], r["joint"]), {})[r["metric"]] = cell
    head = ["controller", "paper row", "joint"] + [METRIC_HEAD[m] for m in METRIC_KEYS]
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    for (key, joint), c in cells.items():
        lines.append("| " + " | ".join([labels[key], PAPER_ROW.get(key) or "—", str(joint)]
                                       + [c[m] for m in METRIC_KEYS]) + " |")
    note = (
        "\nEach cell: measured / paper (relative deviation). Paper: Table 2 of the article "
        "(IAE and ECI printed for joint 1 only). Definitions:\n"
        + "\n".join(f"- {k}: {v}" for k, v in M.DEFINITIONS.items())
    )
    return "\n".join(lines) + "\n" + note


def write_table2_csv(result: dict[str, Any], path) -> Path:
    """Long-format CSV: controller,label,paper_row,joint,metric,measured,paper,rel_deviation."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = table2_rows(result)
    fields = ["controller", "label", "paper_row", "joint", "metric", "measured", "paper", "rel_deviation"]
    with path.open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields)
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else r[k]) for k in fields})
    return path
