"""Benchmark: what the joint physics costs the plant step and the fused closed loop.

Candidate: the two-link arm with every feature active (position limits touched, velocity limits
reported, damping, Coulomb friction, a world-axes and a local link wrench acting). Comparison,
in the same run: the paper's two-link arm, on which no feature is active (the default path).
Both: ``PlantStepper.step`` (compiled engine, 1 ms control period, 10 RK4 sub-steps, as the sim
node) in us per step, and the fused closed loop of Example 4's set-up over ``--horizon`` s at
1 ms / 0.1 ms (steps per second). ``--off-only`` runs only the comparison (for a tree without
``sim.physics``: run it with that tree on PYTHONPATH to time the code before the feature).

    python benchmarks/bench_physics.py [--rounds 5] [--horizon 1.0] [--off-only]
"""
from __future__ import annotations

import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np
from _common import interleaved, log, median, summary

from ptsmc_core.paper import CONTROLLERS, Q0_TWO_LINK
from ptsmc_core.references import ExponentialReference
from ptsmc_core.robot_control.factory import make_controller
from ptsmc_core.robots import RobotModel, RobotSpec, robot_pair
from ptsmc_core.sim.loop import simulate_robot
from ptsmc_core.sim.plant import PlantStepper


def _plants(active: bool):
    plant, nominal = robot_pair(RobotSpec("two_link"), RobotSpec("two_link_nominal"))
    if not active:
        return plant, nominal, {}
    from ptsmc_core.sim.physics import LinkWrench, PlantPhysics

    model = plant.model
    model.lowerPositionLimit, model.upperPositionLimit = np.array([-1.0, -0.5]), np.array([1.2, 0.6])
    model.damping, model.friction = np.array([0.5, 0.3]), np.array([1.0, 2.0])
    model.upperVelocityLimit = np.array([2.0, 3.0])
    model.lowerVelocityLimit = -model.upperVelocityLimit
    plant = RobotModel(model, "two_link_limited", effort_limit=plant.effort_limit)
    physics = PlantPhysics(wrenches=(LinkWrench("link2", (0.0, -20.0, 0.0), axes="world"),
                                     LinkWrench("link1", (5.0, 5.0, 0.0), (0.0, 0.0, 1.0))))
    return plant, nominal, {"physics": physics}


def step_timer(active: bool, steps: int = 2000):
    plant, _, kw = _plants(active)
    stepper = PlantStepper(plant, Q0_TWO_LINK, dt=1e-3, n_sub=10, **kw)
    tau = np.array([40.0, -20.0])

    def measure() -> float:
        stepper.reset(Q0_TWO_LINK)
        t0 = time.perf_counter()
        for _ in range(steps):
            stepper.step(tau)
        return (time.perf_counter() - t0) / steps * 1e6
    return measure


def loop_timer(active: bool, horizon: float):
    plant, nominal, kw = _plants(active)
    name, values = CONTROLLERS["proposed_adaptive"]

    def measure() -> float:
        ctrl = make_controller(name, nominal, values)
        t0 = time.perf_counter()
        run = simulate_robot(plant, ctrl, ExponentialReference(), Q0_TWO_LINK, None, horizon, dt_control=1e-3,
                             dt_plant=1e-4, **kw)
        assert run.metadata["loop"] == "fused", run.metadata["loop_fallback"]
        return (run.n_samples - 1) / (time.perf_counter() - t0)
    return measure


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--horizon", type=float, default=1.0)
    parser.add_argument("--off-only", action="store_true")
    args = parser.parse_args()
    variants = [False] if args.off_only else [False, True]
    for v in variants:  # compile / warm up
        step_timer(v, 10)()
        loop_timer(v, 0.01)()
    steps = interleaved({("on" if v else "off"): step_timer(v) for v in variants}, args.rounds)
    loops = interleaved({("on" if v else "off"): loop_timer(v, args.horizon) for v in variants}, args.rounds)
    details = {"plant_step_us": {k: median(x) for k, x in steps.items()},
               "fused_loop_steps_per_s": {k: median(x) for k, x in loops.items()}}
    log(details)
    if args.off_only:
        print(f"bench physics_off: plant step {details['plant_step_us']['off']:.2f} us; "
              f"fused loop {details['fused_loop_steps_per_s']['off']:.0f} steps/s")
        return
    ratio = details["plant_step_us"]["on"] / details["plant_step_us"]["off"]
    print(summary("physics", details["plant_step_us"]["on"], "us per plant step (all features on)", ratio,
                  "features off (the paper's arm)"), flush=True)
    log(f"fused loop: on {details['fused_loop_steps_per_s']['on']:.0f} steps/s, "
        f"off {details['fused_loop_steps_per_s']['off']:.0f} steps/s")


if __name__ == "__main__":
    main()
