"""The paper's two case studies end to end, in full 6-DOF physics and the point model.

Default run: seed 0 of each (case study x dynamics) and the twin runs that prove the
counters count (point model); seeds 1-4 and the full-model twins are ``slow``
(``make test-slow``). Each run is done once per session and shared by the tests.
"""
from __future__ import annotations

import functools

import pytest

import mjswarm

CASES = ["paper-planar", "paper-3d"]
DYNAMICS = ["full", "point"]


@functools.lru_cache(maxsize=None)
def _run(name: str, dynamics: str, seed: int = 0, disable: tuple = ()) -> dict:
    sc = mjswarm.apply_overrides(mjswarm.load_scenario(name), [f"seed={seed}"])
    return mjswarm.run(sc, dynamics=dynamics, disable=disable, write=False, progress=False).summary


def _describe(s: dict) -> str:
    keys = ("collisions", "min_pair_distance_m", "min_obstacle_clearance_m", "min_building_clearance_m",
            "safety_violations", "completed", "drones_completed", "wall_time_s")
    return ", ".join(f"{k}={s.get(k)}" for k in keys)


def _check_collision_free(s: dict) -> None:
    c = s["collisions"]
    assert s["finished"] and not s["interrupted"] and "error" not in s, _describe(s)
    assert c["drone_drone"] == 0, _describe(s)
    assert c["drone_obstacle"] == 0, _describe(s)
    assert c["drone_building"] == 0, _describe(s)
    assert s["completed"] is True, _describe(s)
    # consistent with the contact counts: no cage ever overlapped an obstacle or wall
    assert s["min_obstacle_clearance_m"] > 0 and s["min_building_clearance_m"] > 0, _describe(s)


@pytest.mark.parametrize("dynamics", DYNAMICS)
@pytest.mark.parametrize("name", CASES)
def test_case_study_seed0_collision_free_and_completes(name, dynamics):
    _check_collision_free(_run(name, dynamics, 0))


@pytest.mark.slow
@pytest.mark.parametrize("seed", [1, 2, 3, 4])
@pytest.mark.parametrize("dynamics", DYNAMICS)
@pytest.mark.parametrize("name", CASES)
def test_case_study_more_seeds_collision_free_and_completes(name, dynamics, seed):
    _check_collision_free(_run(name, dynamics, seed))


def _twin_obstacle(dynamics: str) -> None:
    s = _run("paper-3d", dynamics, 0, ("obstacle",))
    assert s["collisions"]["drone_obstacle"] > 0, _describe(s)
    assert s["min_obstacle_clearance_m"] < 0, _describe(s)


def _twin_collision(dynamics: str) -> None:
    base = _run("paper-3d", dynamics, 0)
    s = _run("paper-3d", dynamics, 0, ("collision",))
    assert s["safety_violations"] > base["safety_violations"], (_describe(base), _describe(s))
    assert s["min_pair_distance_m"] < base["min_pair_distance_m"], (_describe(base), _describe(s))


def test_twin_disable_obstacle_hits_obstacles_point():
    _twin_obstacle("point")


def test_twin_disable_collision_raises_safety_violations_point():
    _twin_collision("point")


@pytest.mark.slow
def test_twin_disable_obstacle_hits_obstacles_full():
    _twin_obstacle("full")


@pytest.mark.slow
def test_twin_disable_collision_raises_safety_violations_full():
    _twin_collision("full")
