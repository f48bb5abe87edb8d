"""The paper's overall law (Eq. 27) for the whole swarm: formation (Eq. 8) + collision
avoidance (Eq. 9-10) + obstacle avoidance (Eq. 11-26), bounded to ``|u_i| <= u_max``.

``SwarmController(scenario, disable=(), seed=None, initial_positions=None)`` runs Alg. 1
(probabilistic Lloyd, with the Lloyd stream of :func:`mjswarm.scenario.rng_streams`) at
construction and assigns the CVT points to the UAVs one-to-one by their initial
positions (scipy ``linear_sum_assignment`` on squared distances; the paper assigns
"the nearest", which need not be one-to-one). Initial positions default to
:func:`mjswarm.scenario.sample_spawn` with the spawn stream of the same seed (what the
simulation loop spawns); pass ``initial_positions`` or call ``reset(p0)`` otherwise.

``compute(t, p, v, obs_pos, obs_vel)`` returns a :class:`ControlOutput`. The obstacle
channel contains Eq. 19 over the obstacles and the sensed building walls plus the guard.

Eq. 27 bound (``gains.saturation``, :func:`bound_command`): 'priority' (default) -- the
safety terms (collision avoidance and the guard) are clipped to u_max first and the
paper's superposition of formation and Eq. 19 is clipped into what is left, so nothing
can cancel the safety terms; 'avoidance' -- all avoidance first, formation in the rest;
'sum' -- the whole sum clipped. u_max = 6 m/s^2 stays under what the tilt-limited
airframe can follow horizontally (g tan 35 deg = 6.9 m/s^2).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from ..errors import CommandError, ConfigError
from ..model.specs import obstacle_positions
from .collision import collision_avoidance
from .formation import FormationTargets, formation_law
from .lloyd import probabilistic_lloyd
from .obstacle import ObstacleGeometry, avoidance, guard, headings, obstacle_surface
from .walls import box_surface, building_arrays

DISABLE_CHOICES = ("formation", "collision", "obstacle", "walls", "guard")


@dataclass(frozen=True)
class ControlOutput:
    """All arrays (N, 3), world frame. ``u`` is the bounded Eq. 27 command; the others are the
    unbounded terms (``obstacle`` = Eq. 19 over obstacles and walls + guard; ``guard`` is
    its guard part)."""

    u: np.ndarray
    formation: np.ndarray
    collision: np.ndarray
    obstacle: np.ndarray
    targets: np.ndarray
    guard: np.ndarray | None = None
    detected: np.ndarray | None = None   # (N, K + B) bool: obstacle / wall points detected (Eq. 11-12 / 20-21)


def _clip(u: np.ndarray, limit) -> np.ndarray:
    n = np.linalg.norm(u, axis=1, keepdims=True)
    return u * np.minimum(1.0, limit / np.maximum(n, 1e-12))


def bound_command(u_f: np.ndarray, u_c: np.ndarray, u_o: np.ndarray, u_g: np.ndarray, u_max: float,
                  rule: str) -> np.ndarray:
    """Eq. 27, ``u = u_f + u_c + u_o`` (u_o here without the guard u_g), bounded to |u_i| <= u_max.

    'priority': the safety terms ``u_c + u_g`` first (clipped to u_max), then the paper's
    superposition ``u_f + u_o`` clipped into the budget left, ``u_max - |u_c + u_g|``;
    'avoidance': ``u_c + u_o + u_g`` first, ``u_f`` into the rest; 'sum': the whole sum clipped.
    """
    if rule == "sum":
        return _clip(u_f + u_c + u_o + u_g, u_max)
    first, second = (u_c + u_g, u_f + u_o) if rule == "priority" else (u_c + u_o + u_g, u_f)
    first = _clip(first, u_max)
    left = u_max - np.linalg.norm(first, axis=1, keepdims=True)
    return first + _clip(second, np.maximum(left, 0.0))


class SwarmController:
    """The swarm controller of the paper (Alg. 1-3, Eq. 8-27), vectorised over UAVs."""

    def __init__(self, scenario, disable=(), seed: int | None = None, initial_positions=None):
        from ..scenario import rng_streams, sample_spawn

        bad = [d for d in disable if d not in DISABLE_CHOICES]
        if bad:
            raise ConfigError(f"disable: unknown law {bad[0]!r}; choose from {', '.join(DISABLE_CHOICES)}")
        self.scenario = scenario
        self.disable = frozenset(disable)
        self.seed = int(scenario.seed if seed is None else seed)
        self.gains = scenario.gains
        self.mode = scenario.mode
        self.n = scenario.drones.count
        self.cage_radius = scenario.drones.airframe.collision_radius
        spawn_rng, lloyd_rng = rng_streams(self.seed)
        if initial_positions is None:
            initial_positions = sample_spawn(scenario.drones, spawn_rng)
        b = scenario.barrier
        self.cvt_points = probabilistic_lloyd(self.n, scenario.lloyd, b.size, lloyd_rng)
        self._lloyd_rng = lloyd_rng
        self.geometry = ObstacleGeometry.from_specs(scenario.obstacles)
        self._blo, self._bhi = building_arrays(scenario.buildings)
        vb = np.asarray(b.velocity, float)
        self.barrier_velocity = vb
        self._fallback = vb if np.linalg.norm(vb) > 0 else np.array([1.0, 0.0, 0.0])
        k, nb = len(self.geometry), len(self._blo)
        self._r_ok = np.concatenate([self.geometry.radii, np.zeros(nb)])
        self._always = np.concatenate([np.ones(k, bool), np.zeros(nb, bool)])
        self.reset(initial_positions)

    # ------------------------------------------------------------------ set-up
    def reset(self, initial_positions) -> None:
        """Assign CVT points to UAVs one-to-one from their initial positions (N, 3) and reset
        the formation-change state."""
        p0 = np.asarray(initial_positions, float)
        if p0.shape != (self.n, 3):
            raise ConfigError(f"initial_positions must have shape ({self.n}, 3), got {p0.shape}")
        self.initial_positions = p0.copy()
        b = self.scenario.barrier
        world0 = np.asarray(b.origin, float)[None, :] + self.cvt_points
        cost = ((p0[:, None, :] - world0[None, :, :]) ** 2).sum(-1)
        _, col = linear_sum_assignment(cost)
        self.assignment = col.astype(np.intp)
        fc = self.scenario.formation_change
        self.formation = FormationTargets(
            self.cvt_points[self.assignment], b, fc, self.scenario.buildings, self.scenario.lloyd,
            self.gains.r_s, self.cage_radius, rng=np.random.default_rng(
                np.random.SeedSequence([self.seed, 1]))
        )

    def set_formation_points(self, points) -> None:
        """Replace the UAVs' formation points (N, 3), barrier frame, UAV order (tests, custom
        formations); the formation-change state is reset and keeps working from them."""
        pts = np.asarray(points, float)
        if pts.shape != (self.n, 3):
            raise ConfigError(f"formation points must have shape ({self.n}, 3), got {pts.shape}")
        self.formation.base = pts.copy()
        self.formation.reset()

    # ------------------------------------------------------------------ control
    def compute(self, t: float, p, v, obs_pos=None, obs_vel=None) -> ControlOutput:
        """Eq. 27 for all UAVs at time t from positions/velocities (N, 3) and obstacle centres
        and velocities (K, 3) (default: the scenario's obstacle motion at t)."""
        p = np.asarray(p, float)
        v = np.asarray(v, float)
        if p.shape != (self.n, 3) or v.shape != (self.n, 3):
            raise CommandError(f"compute: p and v must have shape ({self.n}, 3), got {p.shape} and {v.shape}")
        bad = ~(np.isfinite(p).all(1) & np.isfinite(v).all(1))
        if bad.any():
            raise CommandError(f"compute: non-finite state of drone {int(np.argmax(bad))} at t={t:.3f}s")
        obs = self.scenario.obstacles
        if obs_pos is None:
            obs_pos = obstacle_positions(obs, t)
        if obs_vel is None:
            obs_vel = np.stack([o.velocity_at(t) for o in obs]) if obs else np.zeros((0, 3))
        obs_pos = np.asarray(obs_pos, float).reshape(-1, 3)
        obs_vel = np.asarray(obs_vel, float).reshape(-1, 3)
        g = self.gains
        z3 = np.zeros_like(p)

        targets = self.formation.update(t, p)
        u_f = z3 if "formation" in self.disable else formation_law(p, v, targets, self.barrier_velocity, g)
        u_c = z3 if "collision" in self.disable else collision_avoidance(p, v, g)[0]

        u_o, u_g, det = z3, z3, np.zeros((self.n, 0), bool)
        if "obstacle" not in self.disable:
            q, n_o, d_o = obstacle_surface(p, obs_pos, self.geometry)
            qb, n_b, d_b = box_surface(p, self._blo, self._bhi)
            use_walls = "walls" not in self.disable
            if not use_walls:
                qb, n_b, d_b = qb[:, :0], n_b[:, :0], d_b[:, :0]
            r_ok = self._r_ok[: q.shape[1] + qb.shape[1]]
            always = self._always[: q.shape[1] + qb.shape[1]]
            rel = np.concatenate([p[:, None, :] - q, p[:, None, :] - qb], axis=1)
            h = headings(v, self._fallback, g.heading_min_speed)
            u_o, det = avoidance(p, v, rel, r_ok, always, h, g, self.mode)
            if g.guard and "guard" not in self.disable:
                nn = np.concatenate([n_o, n_b], axis=1)
                dd = np.concatenate([d_o, d_b], axis=1)
                vv = np.concatenate([obs_vel, np.zeros((qb.shape[1], 3))], axis=0)
                u_g = guard(v, nn, dd, vv, self.cage_radius, g)
        u = bound_command(u_f, u_c, u_o, u_g, g.u_max, g.saturation)
        return ControlOutput(u=u, formation=u_f, collision=u_c, obstacle=u_o + u_g, targets=targets,
                             guard=u_g, detected=det)
