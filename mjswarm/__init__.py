"""mjswarm: MuJoCo multi-quadrotor swarms, the pigeon-inspired 3D avoidance paper's case studies.

The notebook API in five lines::

    import mjswarm
    sc = mjswarm.load_scenario("paper-3d")          # or a path to your own .toml / .json
    sc = mjswarm.apply_overrides(sc, ["gains.k_c1=20"])
    res = mjswarm.run(sc, dynamics="point")          # or "full" (6-DOF rigid body, default)
    res.summary["collisions"], res.log["pos"].shape

The heavy modules (MuJoCo world, dynamics, controller) load on the first ``run``.
"""
from __future__ import annotations

from .errors import CommandError, ConfigError, MjSwarmError, RenderError, SimulationError
from .scenario import (
    Scenario,
    apply_overrides,
    list_scenarios,
    load_scenario,
    scenario_from_dict,
    scenario_to_dict,
)

__version__ = "0.1.0"

__all__ = [
    "Scenario", "load_scenario", "list_scenarios", "apply_overrides", "scenario_to_dict",
    "scenario_from_dict", "run", "RunResult", "load_run",
    "MjSwarmError", "ConfigError", "CommandError", "SimulationError", "RenderError",
]


def run(scenario, dynamics: str = "full", **kwargs):
    """Run a scenario (a :class:`Scenario`, a built-in name or a file path); see :func:`mjswarm.sim.run`."""
    from .sim import run as _run

    return _run(scenario, dynamics=dynamics, **kwargs)


def load_run(out_dir):
    """Read a finished (or interrupted) run's ``summary.json`` and ``log.npz``; see :func:`mjswarm.sim.load_run`."""
    from .sim import load_run as _load

    return _load(out_dir)


def __getattr__(name: str):
    if name == "RunResult":
        from .sim import RunResult

        return RunResult
    raise AttributeError(f"module 'mjswarm' has no attribute {name!r}")
