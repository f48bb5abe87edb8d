"""Scenarios as data: one frozen dataclass tree, loaded from TOML or JSON.

Built-ins live in ``assets/scenarios/*.toml`` (``mjswarm list``); a user's own file is
run by path. Every field is validated on construction and an invalid one raises
:class:`mjswarm.errors.ConfigError` naming the field and the value.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from .control.params import BarrierParams, FormationChangeParams, LloydParams, SwarmGains
from .errors import ConfigError, require_choice, require_length, require_positive
from .model.airframe import Airframe
from .model.specs import BuildingSpec, ObstacleSpec


@dataclass(frozen=True)
class DroneParams:
    """How many UAVs, where they start (on the ground, at rest) and their airframe."""

    count: int = 12
    spawn_lo: tuple[float, float] = (0.0, 0.0)      # xy corner of the spawn region (m)
    spawn_hi: tuple[float, float] = (6.0, 6.0)
    min_separation: float = 1.2                     # m, centre to centre, rejection sampling
    airframe: Airframe = field(default_factory=Airframe)

    def __post_init__(self) -> None:
        if not isinstance(self.count, int) or isinstance(self.count, bool) or self.count < 1:
            raise ConfigError(f"drones.count must be a positive integer, got {self.count!r}")
        object.__setattr__(self, "spawn_lo", tuple(float(v) for v in self.spawn_lo))
        object.__setattr__(self, "spawn_hi", tuple(float(v) for v in self.spawn_hi))
        require_length("drones.spawn_lo", self.spawn_lo, 2)
        require_length("drones.spawn_hi", self.spawn_hi, 2)
        require_positive("drones.min_separation", self.min_separation)


@dataclass(frozen=True)
class Scenario:
    name: str = "custom"
    description: str = ""
    mode: str = "3d"                     # obstacle avoidance: 'planar' (Eq. 11-19) | '3d' (Eq. 20-26)
    drones: DroneParams = field(default_factory=DroneParams)
    barrier: BarrierParams = field(default_factory=BarrierParams)
    lloyd: LloydParams = field(default_factory=LloydParams)
    gains: SwarmGains = field(default_factory=SwarmGains)
    formation_change: FormationChangeParams = field(default_factory=FormationChangeParams)
    buildings: tuple[BuildingSpec, ...] = ()
    obstacles: tuple[ObstacleSpec, ...] = ()
    duration: float = 142.5              # s (paper text: 145)
    control_rate_hz: float = 10.0        # swarm controller rate (the paper's dt = 0.1 s)
    timestep: float = 0.002              # physics step (s)
    seed: int = 0

    def __post_init__(self) -> None:
        require_choice("mode", self.mode, ("planar", "3d"))
        require_positive("duration", self.duration)
        require_positive("control_rate_hz", self.control_rate_hz)
        require_positive("timestep", self.timestep)
        object.__setattr__(self, "buildings", tuple(self.buildings))
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        steps = 1.0 / (self.control_rate_hz * self.timestep)
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 1:
            raise ConfigError(
                f"control_rate_hz={self.control_rate_hz} must divide the physics rate 1/timestep="
                f"{1 / self.timestep:g} Hz into a whole number of steps"
            )

    @property
    def physics_steps_per_control(self) -> int:
        return int(round(1.0 / (self.control_rate_hz * self.timestep)))


def rng_streams(seed: int) -> tuple["np.random.Generator", "np.random.Generator"]:
    """Independent generators for (spawn positions, Lloyd sampling) from one seed."""
    import numpy as np

    a, b = np.random.SeedSequence(int(seed)).spawn(2)
    return np.random.default_rng(a), np.random.default_rng(b)


def sample_spawn(drones: DroneParams, rng) -> "np.ndarray":
    """(N, 3) start positions on the ground, uniform in the spawn rectangle, at least
    ``min_separation`` apart (rejection sampling). z is the cage radius plus 1 mm, so
    the collision sphere starts just above the ground plane, at rest.

    The paper samples 8-12 UAVs in a 1 x 1 (text) or 2 x 2 m (code) square; real
    0.7 m cages do not fit there, see docs/paper-choices.md.
    """
    import numpy as np

    lo, hi = np.asarray(drones.spawn_lo), np.asarray(drones.spawn_hi)
    pts: list = []
    for _ in range(20000):
        c = lo + rng.random(2) * (hi - lo)
        if all(np.hypot(*(c - q)) >= drones.min_separation for q in pts):
            pts.append(c)
            if len(pts) == drones.count:
                break
    if len(pts) < drones.count:
        raise ConfigError(
            f"drones.count={drones.count} UAVs do not fit {drones.min_separation} m apart in the spawn region "
            f"{tuple(lo)}..{tuple(hi)}: enlarge drones.spawn_lo/spawn_hi or lower drones.min_separation"
        )
    xy = np.asarray(pts)
    z = np.full((drones.count, 1), drones.airframe.collision_radius + 1e-3)
    return np.hstack([xy, z])
