"""Benchmark 1: the cost of one controller update, against Pinocchio's floor.

Candidate: one adaptive Theorem 3 update (Example 4 gains, EXAMPLE3_PARAMS) including the
nominal dynamics, on the two-link arm and on the 7-DOF Panda. Comparison, in the same run
and the same timing loop: ``pin.crba`` + ``pin.nonLinearEffects`` on the same states (the
floor any Python implementation of a model-based law pays). Batches of the two alternate;
the figures are medians of the per-batch means, in microseconds per call.

    python benchmarks/bench_controller.py [--rounds 41] [--batch 2000]
"""
from __future__ import annotations

import argparse
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np
import pinocchio as pin
from _common import batch_timer, emit, interleaved, log, median, summary

from ptsmc_core.paper import EXAMPLE4_GAINS
from ptsmc_core.params import EXAMPLE3_PARAMS
from ptsmc_core.references import ExponentialReference, HoldReference
from ptsmc_core.robot_control.base import RefSample
from ptsmc_core.robot_control.factory import make_controller
from ptsmc_core.robots import RobotSpec, build_robot, robot_pair


def _states(nominal, reference, n_states: int, seed: int):
    """A cycle of (q, dq, ref) around the reference (errors of a few tenths)."""
    rng = np.random.default_rng(seed)
    nv = nominal.nv
    out = []
    for i in range(n_states):
        ref = reference(0.05 * i)
        q = ref.q + rng.normal(scale=0.3, size=nv)
        dq = ref.dq + rng.normal(scale=0.5, size=nv)
        out.append((q, dq, RefSample(np.array(ref.q), np.array(ref.dq), np.array(ref.ddq))))
    return out


def measure(nominal, reference, rounds: int, batch: int, seed: int = 0) -> dict:
    values = {**EXAMPLE3_PARAMS, **EXAMPLE4_GAINS}
    ctrl = make_controller("adaptive", nominal, values)
    states = _states(nominal, reference, 64, seed)
    m, d = nominal.model, nominal.data
    dt = 1e-4

    def update(i: int):
        q, dq, ref = states[i & 63]
        return ctrl.update(i * dt, q, dq, ref)

    def floor(i: int):
        q, dq, _ = states[i & 63]
        pin.crba(m, d, q)
        return pin.nonLinearEffects(m, d, q, dq)

    for f in (update, floor):  # warm-up
        for i in range(batch):
            f(i)
    ctrl.reset()
    res = interleaved({"update": batch_timer(update, batch), "floor": batch_timer(floor, batch)}, rounds)
    upd, flo = median(res["update"]), median(res["floor"])
    return {"robot": nominal.name, "nv": nominal.nv, "update_us": upd, "floor_us": flo, "ratio": upd / flo,
            "update_min_us": min(res["update"]), "floor_min_us": min(res["floor"]),
            "rounds": rounds, "batch": batch}


def run(rounds: int = 41, batch: int = 2000) -> dict:
    _, two_link = robot_pair(RobotSpec("two_link"), RobotSpec("two_link_nominal"))
    panda = build_robot("panda", inertia_scale=1.2)
    two = measure(two_link, ExponentialReference(), rounds, batch)
    log(f"controller two-link: update {two['update_us']:.2f} us, floor {two['floor_us']:.2f} us, "
        f"ratio {two['ratio']:.2f}")
    pan = measure(panda, HoldReference(panda.home + 0.1), rounds, max(200, batch // 2))
    log(f"controller panda: update {pan['update_us']:.2f} us, floor {pan['floor_us']:.2f} us, ratio {pan['ratio']:.2f}")
    line = summary(
        "controller_update", two["update_us"], "us", two["ratio"],
        f"crba+nonLinearEffects floor {two['floor_us']:.3g} us (two-link adaptive Theorem 3, median)",
        f"panda 7-DOF {pan['update_us']:.3g} us, ratio {pan['ratio']:.3g} vs floor {pan['floor_us']:.3g} us",
    )
    return {"name": "controller_update", "line": line, "two_link": two, "panda": pan}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=41)
    ap.add_argument("--batch", type=int, default=2000)
    a = ap.parse_args(argv)
    emit(run(a.rounds, a.batch))


if __name__ == "__main__":
    main()
