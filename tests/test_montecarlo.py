"""Monte Carlo API: reproducible cases, and the same results whatever the engine."""
from __future__ import annotations

import concurrent.futures
import multiprocessing
import pickle

import pytest

from ptsmc_core.montecarlo import MonteCarloCase, run_case, run_many, sample_cases, summarize

T_END = 0.05  # 500 steps per run: the engines are under test here, not the controller


def _comparable(results):
    """The results without the wall time (the only field that may differ between runs)."""
    return [{k: v for k, v in r.items() if k != "wall_time_s"} for r in results]


@pytest.fixture(scope="module")
def cases():
    return sample_cases(4, seed=7, t_end=T_END)


@pytest.fixture(scope="module")
def serial(cases):
    return run_many(cases)


def test_cases_are_reproducible_and_independent_of_n():
    a, b = sample_cases(5, seed=3), sample_cases(3, seed=3)
    assert a[:3] == b
    assert sample_cases(3, seed=4) != b
    assert len({c.q0 for c in a}) == 5  # distinct draws
    for c in a:
        params = dict(c.plant_params)
        assert set(params) == {"m1", "m2", "I1", "I2"} and all(v > 0 for v in params.values())
    assert pickle.loads(pickle.dumps(a[0])) == a[0]
    with pytest.raises(ValueError):
        sample_cases(2, model_error=1.5)
    with pytest.raises(ValueError):
        sample_cases(2, controller="nope")


def test_run_case_metrics(serial, cases):
    r = serial[0]
    assert r["case"]["index"] == 0 and r["case"]["q0"] == cases[0].q0
    assert not r["diverged"] and r["t_reached"] == pytest.approx(T_END)
    assert len(r["ts"]) == len(r["e_ss"]) == len(r["tau_max"]) == 2
    assert pickle.loads(pickle.dumps(r)) == r
    s = summarize(serial)
    assert s["n"] == 4 and s["n_diverged"] == 0


def test_process_pool_matches_serial(cases, serial):
    parallel = run_many(cases, "process", n_workers=2)
    assert _comparable(parallel) == _comparable(serial)


def test_executor_objects_match_serial(cases, serial):
    seen = []
    with concurrent.futures.ThreadPoolExecutor(2) as ex:  # the submit()/result() interface
        got = run_many(cases, ex, progress=lambda done, total: seen.append((done, total)))
    assert _comparable(got) == _comparable(serial)
    assert seen == [(i, 4) for i in range(1, 5)]
    with multiprocessing.get_context("spawn").Pool(2) as pool:  # the map() interface (as ray's Pool)
        assert _comparable(run_many(cases, pool)) == _comparable(serial)


def test_dask_local_cluster_matches_serial(cases, serial):
    pytest.importorskip("distributed")
    assert _comparable(run_many(cases[:2], "dask", n_workers=2)) == _comparable(serial[:2])


def test_bad_executor():
    with pytest.raises(ValueError):
        run_many([], "threads")
    with pytest.raises(TypeError):
        run_many(sample_cases(1, t_end=T_END), object())
    assert run_case(MonteCarloCase(0, 0, (), (-1.0, 0.0), (0.0, 0.0), t_end=T_END))["case"]["plant_params"] == ()
