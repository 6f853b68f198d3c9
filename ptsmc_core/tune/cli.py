"""``ptsmc tune --params-file FILE``: the smallest Tc1 + Tc2 the effort limits afford, and the bounds.

The parser is built without numpy or the models (the command line starts fast); the command
imports them. Bad input gets one line on stderr and exit status 2.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

EXIT_BAD_INPUT = 2


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "tune", help="Choose Tc1, Tc2 under effort limits (and the bounds b0, b1, b2) for a params file",
        description="Find the smallest Tc1 + Tc2 (the file's Tc1:Tc2 split kept) at which the commanded, "
                    "unclamped peak |tau_i| stays within the effort limit on every joint, over the run and over "
                    "sampled initial errors and model scalings; optionally convert a joint-torque disturbance "
                    "bound into the acceleration-level bounds b0 (b1, b2) through the nominal model.")
    p.add_argument("--params-file", required=True, help="params file with both nodes' sections")
    p.add_argument("--effort-limit", type=float, nargs="+", metavar="L",
                   help="limit per joint or one for all (default: the controller section's, else the nominal model's)")
    p.add_argument("--q0-box", type=float, nargs="+", metavar="D", help="sample q0 within ± D of the file's q0")
    p.add_argument("--mass-scale", type=float, nargs=2, metavar=("MIN", "MAX"),
                   help="sample the true model's masses scaled by a factor in [MIN, MAX]")
    p.add_argument("--samples", type=int, default=None,
                   help="sampled cases besides the file's (default: 8 with --q0-box/--mass-scale, else 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the sampled cases (default 0)")
    p.add_argument("--duration", type=float, default=5.0,
                   help="run length per case (s; longer where 1.5 (Tc1 + Tc2) + 1 s needs it; default 5)")
    p.add_argument("--tc-range", type=float, nargs=2, default=(0.05, 20.0), metavar=("MIN", "MAX"),
                   help="range of Tc1 + Tc2 swept (s; default 0.05 20)")
    p.add_argument("--grid", type=int, default=17, help="log-spaced grid points over the range (default 17)")
    p.add_argument("--rel-tol", type=float, default=0.01, help="bisection tolerance on Tc1 + Tc2 (default 0.01)")
    p.add_argument("--settle-tol", type=float, default=1e-3, help="settling threshold on |e_i| (default 1e-3)")
    p.add_argument("--disturbance-torque", type=float, nargs="+", metavar="D",
                   help="joint-torque bound (N m or N) -> b0 through the nominal model; used in the sweep")
    p.add_argument("--disturbance-torque-q", type=float, nargs="+", metavar="D1", help="... per |q| -> b1")
    p.add_argument("--disturbance-torque-dq2", type=float, nargs="+", metavar="D2", help="... per dq^2 -> b2")
    p.add_argument("--bound-samples", type=int, default=2000, help="configurations sampled for the bounds")
    p.add_argument("--bounds-only", action="store_true", help="only the bounds guidance (no effort limit needed)")
    p.add_argument("--no-check", action="store_true", help="skip the independent check simulation")
    p.add_argument("--json", metavar="OUT", help="write the result as JSON")
    p.add_argument("--write-params", metavar="OUT.yaml", help="write FILE with the recommended values")
    p.add_argument("--plot", metavar="OUT.png", help="plot Tc -> peak torque and settling time")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from .sweep import TuneError

    try:
        return _run(args)
    except TuneError as exc:
        print(f"ptsmc tune: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


def _fmt(values, spec: str = ".4g") -> str:
    return "[" + ", ".join("inf" if not math.isfinite(v) else format(v, spec) for v in values) + "]"


def _run(args: argparse.Namespace) -> int:
    from ..scenario import ConfigError, Scenario
    from .sweep import TUNABLE, TuneError, TuneProblem, make_cases, recommend

    wall0 = time.perf_counter()
    path = Path(args.params_file)
    if not path.is_file():
        raise TuneError(f"--params-file {path}: no such file")
    try:
        scenario = Scenario.from_params_file(path)
    except (ConfigError, ValueError, OSError) as exc:
        raise TuneError(f"--params-file {path}: {exc}") from None
    config = scenario.controller
    kind = config.values["controller"]
    if kind not in TUNABLE:
        raise TuneError(f"controller = {kind!r} has no predefined times to tune (the proposed laws: ptsmc, adaptive)")
    n = config.n
    result: dict[str, Any] = {"params_file": str(path), "controller": kind, "nominal": config.nominal.name,
                              "plant": scenario.sim.plant.name, "joint_names": list(config.nominal.joint_names)}
    overrides: dict[str, Any] = {}
    if args.disturbance_torque or args.disturbance_torque_q or args.disturbance_torque_dq2:
        overrides = _bounds(args, scenario, result)
    if args.bounds_only:
        return _finish(args, result, scenario, overrides, wall0)

    limit = _limit(args, config, n)
    cases = make_cases(scenario, args.q0_box, tuple(args.mass_scale) if args.mass_scale else None,
                       args.samples if args.samples is not None else (8 if args.q0_box or args.mass_scale else 0),
                       args.seed)
    problem = TuneProblem(scenario, limit, cases, args.duration, args.settle_tol, overrides)
    v = config.values
    print(f"ptsmc tune: {path.name}: {kind} on {config.nominal.name} (plant {scenario.sim.plant.name}), "
          f"Tc1:Tc2 = {problem.split:.3g}:{1 - problem.split:.3g} (file: {v['Tc1']:g} + {v['Tc2']:g} s), "
          f"effort limit {_fmt(limit)}, {len(cases)} case(s)", flush=True)
    rec = recommend(problem, tuple(args.tc_range), args.grid, args.rel_tol,
                    progress=lambda p: print(f"  Tc1 + Tc2 = {p.total:8.4g} s: tau_max {_fmt(p.tau_max)}"
                                             f"{'' if p.feasible else '  > limit'}", flush=True))
    best = rec.best
    result.update(
        effort_limit=limit.tolist(), split=problem.split, cases=[c.describe() for c in cases],
        Tc1=best.Tc1, Tc2=best.Tc2, tau_max=best.tau_max.tolist(),
        settling_time=best.as_dict()["settling_time"], curve=[p.as_dict() for p in rec.curve],
        at_margin={"factor": rec.margin, **rec.below.as_dict()}, tight=(not rec.below.feasible), runs=problem.runs,
        file_Tc1=v["Tc1"], file_Tc2=v["Tc2"])
    print(_table(rec, limit))
    print(f"recommended: Tc1 = {best.Tc1:.4g} s, Tc2 = {best.Tc2:.4g} s (Tc1 + Tc2 = {best.total:.4g} s); "
          f"tau_max {_fmt(best.tau_max)}, settling {_fmt(best.settling_time)} s")
    lowest = min(p.total for p in rec.curve if p is not rec.below)
    print(f"at {rec.margin:g} x: tau_max {_fmt(rec.below.tau_max)} "
          + ("exceeds the limit (the recommendation is tight)" if not rec.below.feasible else
             f"still within the limit: lower --tc-range MIN ({lowest:g} s)" if best.total <= lowest * (1 + 1e-12)
             else "still within the limit (not tight: the peak is not monotone in Tc here)"))
    if not args.no_check:
        result["check"] = _check(problem, rec)
        c = result["check"]
        print(f"check (Python loop, Pinocchio plant, clamp at the limit): clamped steps {c['at']['n_clamped_steps']} "
              f"at the recommendation, {c['below']['n_clamped_steps']} at {rec.margin:g} x; "
              f"agrees: {c['agrees']}")
    overrides = {**overrides, "Tc1": best.Tc1, "Tc2": best.Tc2}
    if args.plot:
        from .plot import plot_tradeoff

        result["plot"] = str(plot_tradeoff(rec, limit, Path(args.plot), f"ptsmc tune: {path.name}"))
        print(f"plot: {result['plot']}")
    return _finish(args, result, scenario, overrides, wall0)


def _limit(args: argparse.Namespace, config, n: int):
    import numpy as np

    from .sweep import TuneError

    if args.effort_limit:
        if len(args.effort_limit) not in (1, n) or not all(x > 0.0 for x in args.effort_limit):
            raise TuneError(f"--effort-limit takes one positive value or one per joint ({n}), got {args.effort_limit}")
        limit = np.broadcast_to(np.asarray(args.effort_limit, dtype=float), (n,)).copy()
    else:
        limit = np.asarray(config.controller().effort_limit, dtype=float)
    if not np.isfinite(limit).any():
        raise TuneError(f"no effort limit anywhere: give --effort-limit or set effort_limit in the controller "
                        f"section (the nominal model {config.nominal.name!r} has none)")
    return limit


def _bounds(args: argparse.Namespace, scenario, result: dict[str, Any]) -> dict[str, Any]:
    """The bounds guidance; returns the controller values it sets (b0.. for Theorem 2, the initial
    estimates b0_hat_init.. for Theorem 3)."""
    import numpy as np

    from .bounds import acceleration_bounds
    from .sweep import TuneError

    config = scenario.controller
    q0, _ = scenario.sim.initial_state()
    ref = config.reference(q0)
    along = np.array([np.broadcast_to(ref(t).q, (config.n,)) for t in np.linspace(0.0, args.duration, 200)])
    try:
        guide = acceleration_bounds(config.nominal, args.disturbance_torque or [0.0], args.disturbance_torque_q,
                                    args.disturbance_torque_dq2, samples=args.bound_samples, seed=args.seed,
                                    extra=np.vstack((q0, along)))
    except ValueError as exc:
        raise TuneError(str(exc)) from None
    result["bounds"] = guide.as_dict()
    suffix = "_hat_init" if config.values["controller"] == "adaptive" else ""
    print(f"bounds through M0 of {config.nominal.name} ({guide.n_configurations} configurations): "
          + ", ".join(f"{name}{suffix} = {_fmt(values)}" for name, values in guide.b.items())
          + f"; max sum_j |M0^-1_ij| = {_fmt(guide.inv_mass_max)} per N m")
    return {f"{name}{suffix}": values for name, values in guide.b.items()}


def _check(problem, rec) -> dict[str, Any]:
    """An independent simulation of the file's case: the Python-driven loop on the Pinocchio plant
    engine, clamped at the limit, at the recommendation and at the margin."""
    import numpy as np

    from ..sim.loop import simulate_robot

    config, sim = problem.scenario.controller, problem.scenario.sim
    case = problem.cases[0]
    out = {}
    for key, point in (("at", rec.best), ("below", rec.below)):
        values = {**config.values, **problem.controller_values, "Tc1": point.Tc1, "Tc2": point.Tc2}
        controller = config.controller(values)
        controller.set_effort_limit(math.inf)
        run = simulate_robot(case.plant, controller, config.reference(case.q0, values), case.q0, case.dq0,
                             problem.horizon(point.total), disturbance=sim.disturbance(), dt_control=sim.dt_control,
                             dt_plant=sim.values["dt_plant"], effort_limit=problem.limit, engine="pinocchio",
                             loop="python", on_diverge="stop")
        out[key] = {"Tc1": point.Tc1, "Tc2": point.Tc2, "tau_max": np.abs(run.tau_cmd).max(axis=0).tolist(),
                    "n_clamped_steps": run.metadata["n_clamped_steps"], "loop": run.metadata["loop"],
                    "engine": run.metadata["engine"]}
    out["agrees"] = (out["at"]["n_clamped_steps"] == 0) == rec.best.feasible and (
        out["below"]["n_clamped_steps"] > 0) == (not rec.below.feasible)
    return out


def _table(rec, limit) -> str:
    n = limit.size
    head = ["Tc1 + Tc2", "Tc1", "Tc2", *(f"tau_max{j + 1}" for j in range(n)), *(f"ts{j + 1}" for j in range(n)),
            "clamped"]
    rows = [[f"{p.total:.4g}", f"{p.Tc1:.4g}", f"{p.Tc2:.4g}", *(f"{x:.4g}" for x in p.tau_max),
             *("-" if not math.isfinite(x) else f"{x:.3g}" for x in p.settling_time), f"{100 * p.clamped_share:.1f} %"]
            for p in rec.curve]
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(head)]
    line = lambda r: "  ".join(c.rjust(w) for c, w in zip(r, widths))  # noqa: E731
    return "\n".join([line(head), *map(line, rows)])


def _finish(args: argparse.Namespace, result: dict[str, Any], scenario, overrides: dict[str, Any],
            wall0: float) -> int:
    from ..jsonable import jsonable

    if args.write_params:
        result["written"] = str(_write_params(Path(args.params_file), Path(args.write_params), scenario, overrides))
        print(f"params: {result['written']}")
    result["wall_time_s"] = time.perf_counter() - wall0
    if args.json:
        out = Path(args.json)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(jsonable(result), indent=2))
        print(f"json: {out}")
    print(f"wall time: {result['wall_time_s']:.1f} s")
    return 0


def _write_params(source: Path, out: Path, scenario, overrides: dict[str, Any]) -> Path:
    from ..scenario import CONTROLLER_NODE, CONTROLLER_NODE_SCHEMA, SIM_NODE, SIM_SCHEMA, render_params_yaml

    changes = ", ".join(f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}" for k, v in overrides.items())
    header = f"Written by ptsmc tune from {source.name}: {changes or 'no change'}"
    text = render_params_yaml([(CONTROLLER_NODE, CONTROLLER_NODE_SCHEMA, {**scenario.controller.values, **overrides}),
                               (SIM_NODE, SIM_SCHEMA, scenario.sim.values)], header)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text)
    return out
