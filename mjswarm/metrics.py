"""Run metrics: collisions counted from MuJoCo contact data, and kinematic safety measures.

Two accumulators, both vectorised over drones, fed by :mod:`mjswarm.sim`:

:class:`ContactTracker` (every physics step)
    Reads ``data.contact`` (geom pairs and ``dist``), classifies each contact through
    :attr:`World.geom_kind` / :attr:`World.geom_index` (no string parsing) and keeps, per
    *pair of bodies* (drone-drone, drone-obstacle, drone-building, drone-ground):

    * a contact counts only when ``dist <= 0`` (MuJoCo also reports contacts inside the
      geom margin, with ``dist > 0``);
    * a **collision event** is a pair coming into contact after not touching: one impact is
      one event however many physics steps and contact points it spans. A pair that
      separates for less than ``rearm_s`` (default 0.05 s) and touches again is the same
      impact (contact chatter of a sliding or bouncing cage), not a new one;
    * the ground counts only after that drone's take-off (its altitude once exceeded
      ``takeoff_altitude``, default 0.5 m): resting on the ground before lift-off is no
      collision;
    * ``contact_steps``: physics steps x pairs in contact, by kind;
    * ``collision_pairs``: distinct pairs ever in contact, by kind (a drone pushed
      repeatedly against an obstacle, bouncing off and back every ~0.1 s, makes one
      event per re-contact but one pair).

:class:`KinematicMetrics`
    * every physics step: minimum centre-to-centre pair distance (all pairs, all time),
      minimum obstacle and building clearance (surface of the obstacle / building box to
      the surface of the drone's collision sphere, negative when penetrating);
    * at the control rate (each swarm-controller sample, the paper's dt = 0.1 s):
      ``safety_violations`` = pair-samples with ||p_ij|| < r_s (Eq. 10's safety range);
      formation RMS error against the controller's targets after deployment
      (t >= ``deploy_time``, default 20 s, when the flock has reached the barrier); maximum
      altitude deviation from the barrier altitude after deployment;
    * ``completed``: every drone passed the buildings' far end x_max (or, without
      buildings, the far side of the furthest obstacle).
"""
from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.distance import pdist

from .geometry import box_distance, cylinder_distance, obstacle_distance, sphere_distance  # noqa: F401 (re-exported)

# Same numbering as mjswarm.model.world (kept here so this module imports without MuJoCo).
GEOM_GROUND, GEOM_BUILDING, GEOM_OBSTACLE, GEOM_DRONE, GEOM_OTHER = 0, 1, 2, 3, 4

#: summary key of each GEOM_* kind of the other party of a drone contact
KIND_KEYS = {
    GEOM_DRONE: "drone_drone",
    GEOM_OBSTACLE: "drone_obstacle",
    GEOM_BUILDING: "drone_building",
    GEOM_GROUND: "drone_ground",
}
KIND_ORDER = ("drone_drone", "drone_obstacle", "drone_building", "drone_ground")
_NK = 5  # number of GEOM_* kinds, for the pair key


class ContactTracker:
    """Collision events and contact steps from MuJoCo contacts (see the module docstring).

    Args:
      geom_kind, geom_index: (ngeom,) arrays of the world (:attr:`World.geom_kind`,
        :attr:`World.geom_index`): GEOM_* kind and drone/building/obstacle index (-1 ground).
      n_drones: number of drones.
      takeoff_altitude: a drone's ground contacts count once its altitude exceeded this (m).
      rearm_s: a pair must be apart at least this long before a new contact is a new event
        (0: any step without contact separates two events).
      dt: the physics timestep (s); consecutive steps of contact are one impact.

    Per step: :meth:`update` (from ``MjData``) or :meth:`update_arrays` (synthetic
    contacts, for tests); :meth:`observe_altitude` with the drones' z (the simulation
    calls it at the control rate). Results: :attr:`collisions`, :attr:`contact_steps`,
    :meth:`events`.
    """

    def __init__(self, geom_kind, geom_index, n_drones: int, *, takeoff_altitude: float = 0.5,
                 rearm_s: float = 0.05, dt: float = 0.002):
        self.geom_kind = np.asarray(geom_kind, dtype=np.int64)
        self.geom_index = np.asarray(geom_index, dtype=np.int64)
        self.n = int(n_drones)
        nb = int(self.geom_index.max(initial=0))
        self._m = max(self.n, nb + 1) + 1  # pair key radix for the other party's index + 1
        self.takeoff_altitude = float(takeoff_altitude)
        self.rearm_s = float(rearm_s)
        self.dt = float(dt)
        self.airborne = np.zeros(self.n, dtype=bool)
        self._kind_counts = np.zeros(_NK, dtype=np.int64)      # events by GEOM_* kind
        self._step_counts = np.zeros(_NK, dtype=np.int64)      # pair-steps by kind
        # Pairs seen in contact, sorted keys, and the last time each was in contact.
        self._mem_keys = np.zeros(0, dtype=np.int64)
        self._mem_t = np.zeros(0, dtype=np.float64)
        self._ev_t: list[np.ndarray] = []
        self._ev_key: list[np.ndarray] = []
        self._ev_count = 0

    @classmethod
    def for_world(cls, world, **kw) -> "ContactTracker":
        kw.setdefault("dt", float(world.model.opt.timestep))
        return cls(world.geom_kind, world.geom_index, world.n_drones, **kw)

    # ------------------------------------------------------------------ input
    def observe_altitude(self, z) -> None:
        """Mark drones whose centre altitude exceeds ``takeoff_altitude`` as airborne."""
        self.airborne |= np.asarray(z) > self.takeoff_altitude

    def update(self, t: float, data) -> None:
        """Process the active contacts of ``data`` (``mujoco.MjData``) at time t."""
        n = data.ncon
        if n == 0:
            return
        c = data.contact
        g = getattr(c, "geom", None)
        if g is None:  # pragma: no cover - MuJoCo < 3.1 has only geom1 / geom2
            self.update_arrays(t, c.geom1[:n], c.geom2[:n], c.dist[:n])
        else:
            self.update_arrays(t, g[:n, 0], g[:n, 1], c.dist[:n])

    def update_arrays(self, t: float, geom1, geom2, dist) -> None:
        """Process contacts given as geom id arrays and signed distances (ncon,)."""
        dist = np.asarray(dist)
        if dist.size == 0:
            return
        touch = dist <= 0.0
        if not touch.any():
            return
        g1 = np.asarray(geom1)[touch]
        g2 = np.asarray(geom2)[touch]
        k1, k2 = self.geom_kind[g1], self.geom_kind[g2]
        i1, i2 = self.geom_index[g1], self.geom_index[g2]
        # Put the drone first; for drone-drone the lower index first.
        swap = (k1 != GEOM_DRONE) | ((k2 == GEOM_DRONE) & (i2 < i1))
        a = np.where(swap, i2, i1)
        ka = np.where(swap, k2, k1)
        other = np.where(swap, k1, k2)
        b = np.where(swap, i1, i2)
        b = np.where(other == GEOM_GROUND, -1, b)
        keep = (ka == GEOM_DRONE) & (other != GEOM_OTHER) & ~((other == GEOM_DRONE) & (a == b))
        keep &= (other != GEOM_GROUND) | self.airborne[np.clip(a, 0, self.n - 1)]
        if not keep.any():
            return
        keys = np.unique((a[keep] * _NK + other[keep]) * self._m + (b[keep] + 1))
        self._step_counts += np.bincount((keys // self._m) % _NK, minlength=_NK)
        # New events: keys not in memory, or apart (not touching) for longer than rearm_s:
        # last seen more than one step + rearm_s ago.
        mk, mt = self._mem_keys, self._mem_t
        pos = np.searchsorted(mk, keys)
        found = pos < mk.size
        found[found] = mk[pos[found]] == keys[found]
        recent = np.zeros(keys.size, dtype=bool)
        recent[found] = (t - mt[pos[found]]) <= self.dt + self.rearm_s + 1e-9
        new = keys[~recent]
        if new.size:
            self._ev_t.append(np.full(new.size, float(t)))
            self._ev_key.append(new)
            self._ev_count += new.size
            self._kind_counts += np.bincount((new // self._m) % _NK, minlength=_NK)
        # Update memory: refresh times of known keys, insert unknown ones (kept sorted).
        if found.any():
            mt[pos[found]] = t
        if (~found).any():
            ins = keys[~found]
            allk = np.concatenate([mk, ins])
            allt = np.concatenate([mt, np.full(ins.size, float(t))])
            order = np.argsort(allk, kind="stable")
            self._mem_keys, self._mem_t = allk[order], allt[order]

    # ------------------------------------------------------------------ results
    @property
    def collisions(self) -> dict:
        """Collision events by kind: {'drone_drone', 'drone_obstacle', 'drone_building', 'drone_ground'}."""
        return {KIND_KEYS[k]: int(self._kind_counts[k]) for k in KIND_KEYS}

    @property
    def contact_steps(self) -> dict:
        """Physics steps x pairs in contact (dist <= 0), by kind."""
        return {KIND_KEYS[k]: int(self._step_counts[k]) for k in KIND_KEYS}

    @property
    def collision_pairs(self) -> dict:
        """Distinct body pairs that were ever in contact, by kind (a drone rattling against
        one obstacle gives several events but one pair)."""
        counts = np.bincount((self._mem_keys // self._m) % _NK, minlength=_NK)
        return {KIND_KEYS[k]: int(counts[k]) for k in KIND_KEYS}

    @property
    def n_events(self) -> int:
        return self._ev_count

    def events(self) -> dict:
        """Event arrays of the log: ``event_t`` (E,), ``event_kind`` (GEOM_* of the other
        party), ``event_a`` (drone), ``event_b`` (other drone / building / obstacle, -1 ground)."""
        if self._ev_key:
            keys = np.concatenate(self._ev_key)
            t = np.concatenate(self._ev_t)
        else:
            keys = np.zeros(0, dtype=np.int64)
            t = np.zeros(0)
        b = keys % self._m - 1
        kind = (keys // self._m) % _NK
        a = keys // (self._m * _NK)
        return {"event_t": t, "event_kind": kind.astype(np.int64), "event_a": a.astype(np.int64),
                "event_b": b.astype(np.int64)}


def min_pair_distance(p: np.ndarray) -> float:
    """Smallest centre-to-centre distance among the rows of p (inf for fewer than 2)."""
    n = p.shape[0]
    if n < 2:
        return math.inf
    if n <= 64:
        return float(pdist(p).min())
    d, _ = cKDTree(p).query(p, k=2)
    return float(d[:, 1].min())


class KinematicMetrics:
    """Distances, safety violations, formation error, altitude deviation and completion
    (see the module docstring for when each is evaluated).

    Args:
      scenario: :class:`mjswarm.scenario.Scenario` (buildings, obstacles, r_s, barrier).
      deploy_time: s; formation error and altitude deviation are taken for t >= it.
    """

    def __init__(self, scenario, *, deploy_time: float = 20.0):
        self.n = scenario.drones.count
        self.r_cage = scenario.drones.airframe.collision_radius
        self.r_s = scenario.gains.r_s
        self.z_barrier = scenario.barrier.origin[2]
        self.deploy_time = float(deploy_time)
        obs = scenario.obstacles
        self._shape = np.array([1 if o.shape == "cylinder" else 0 for o in obs], dtype=int)
        self._radius = np.array([o.radius for o in obs], float)
        self._height = np.array([o.height for o in obs], float)
        b = scenario.buildings
        self._lo = np.array([x.lo for x in b], float).reshape(len(b), 3)
        self._hi = np.array([x.hi for x in b], float).reshape(len(b), 3)
        self._all_spheres = bool(self._shape.size) and not self._shape.any()
        self._iu = np.triu_indices(self.n, 1) if 1 < self.n <= 64 else None
        if b:
            self.x_goal = float(self._hi[:, 0].max())
        elif obs:
            self.x_goal = float(max(o.position(scenario.duration)[0] + o.radius for o in obs))
        else:
            self.x_goal = None
        self.min_pair = math.inf
        self.min_pair_after_deploy = math.inf
        self.min_obstacle = math.inf
        self.min_building = math.inf
        self.safety_violations = 0
        self._sq_err = 0.0
        self._n_err = 0
        self.max_alt_dev = 0.0
        self._n_after = 0  # control samples after deployment
        self.max_x = np.full(self.n, -np.inf)

    def observe_step(self, t: float, p: np.ndarray, obs_pos: np.ndarray) -> None:
        """Every physics step: minimum pair distance and clearances (a fused numpy path:
        this runs ~70k times per paper run)."""
        if self._iu is not None:
            d = p[self._iu[0]] - p[self._iu[1]]
            dmin = math.sqrt(float(np.einsum("ij,ij->i", d, d).min()))
        else:
            dmin = min_pair_distance(p)
        if dmin < self.min_pair:
            self.min_pair = dmin
        if dmin < self.min_pair_after_deploy and t >= self.deploy_time:
            self.min_pair_after_deploy = dmin
        if self._radius.size:
            if self._all_spheres:
                c = float(sphere_distance(p, obs_pos, self._radius).min()) - self.r_cage
            else:
                c = float(obstacle_distance(p, obs_pos, self._shape, self._radius, self._height).min()) - self.r_cage
            if c < self.min_obstacle:
                self.min_obstacle = c
        if self._lo.shape[0]:
            c = float(box_distance(p, self._lo, self._hi).min()) - self.r_cage
            if c < self.min_building:
                self.min_building = c

    def observe_control(self, t: float, p: np.ndarray, targets: np.ndarray | None) -> None:
        """At the control rate: safety violations (pairs inside r_s, via cKDTree), formation
        error and altitude deviation after deployment, progress along x."""
        if self.n > 1:
            self.safety_violations += len(cKDTree(p).query_pairs(self.r_s))
        np.maximum(self.max_x, p[:, 0], out=self.max_x)
        if t >= self.deploy_time:
            self._n_after += 1
            if targets is not None:
                e = p - targets
                self._sq_err += float(np.einsum("ij,ij->", e, e))
                self._n_err += p.shape[0]
            dev = float(np.abs(p[:, 2] - self.z_barrier).max())
            if dev > self.max_alt_dev:
                self.max_alt_dev = dev

    @property
    def formation_rms_error(self) -> float | None:
        return math.sqrt(self._sq_err / self._n_err) if self._n_err else None

    @property
    def completed(self) -> bool | None:
        if self.x_goal is None:
            return None
        return bool((self.max_x > self.x_goal).all())

    def summary(self) -> dict:
        def f(x):
            return None if x is None or not math.isfinite(x) else float(x)

        return {
            "min_pair_distance_m": f(self.min_pair),
            "min_pair_distance_after_deployment_m": f(self.min_pair_after_deploy),
            "min_obstacle_clearance_m": f(self.min_obstacle),
            "min_building_clearance_m": f(self.min_building),
            "safety_violations": int(self.safety_violations),
            "formation_rms_error_m": f(self.formation_rms_error),
            "completed": self.completed,
            "drones_completed": int((self.max_x > self.x_goal).sum()) if self.x_goal is not None else None,
            "max_altitude_deviation_m": f(self.max_alt_dev) if self._n_after else None,
            "deployment_time_s": self.deploy_time,
            "completion_x_m": self.x_goal,
        }
