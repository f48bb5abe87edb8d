"""Full 6-DOF against the simplified point-mass model: where the point mass stops
predicting the rigid body (``mjswarm compare``).

The paper designs every law on the point mass of Eq. 2-3 (p' = v, v' = u) and leaves
the attitude subsystem of Eq. 1 out. This module runs one scenario with both dynamics
backends (:mod:`mjswarm.dynamics.full`: free-joint rigid body, attitude loop, rotor
thrust limits, motor lag; :mod:`mjswarm.dynamics.point`: force m (u + g k) on a point
mass in the same MuJoCo scene) on identical seeds, and measures, from the two logs
only (``log.npz`` of :func:`mjswarm.sim.run`):

- position deviation between the models, per drone and overall (RMS, max), also split
  into calm flight and avoidance (|u_obstacle| or |u_collision| nonzero, Eq. 9-10 and
  Eq. 13-19 / 20-26 active);
- per model: minimum pair distance (centre to centre, the paper's Fig. 9/11), surface
  clearances to obstacles and buildings, contact-counted collisions, safety violations
  (pairs closer than r_s, Eq. 10), control effort (integral of |u|^2 dt, u of Eq. 27),
  fraction of time any rotor saturates (full model), maximum tilt, how well the
  realised acceleration follows the command u (RMS of u minus the finite difference of
  the logged velocity; ~0 for the point model, which checks the pipeline), and the time
  for the last UAV to pass the buildings.

Sweeps over any scenario field (``--sweep control_rate_hz=5,10,20,50``) show where the
models part. Results go to ``comparison.json`` (per seed and aggregated mean/min/max),
a printed table, optional figures and a side-by-side video (full | point).
"""
from __future__ import annotations

import dataclasses
import json
import math
import sys
import time
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from .errors import ConfigError, MjSwarmError, SimulationError
from .geometry import box_distance, obstacle_distance
from .model.airframe import Airframe
from .scenario import load_scenario
from .sim import load_run

__all__ = [
    "SATURATION_BAND",
    "DEPLOY_TIME",
    "compare_logs",
    "deviation_series",
    "pair_distance_series",
    "obstacle_clearance_series",
    "building_clearance_series",
    "avoidance_mask",
    "accel_tracking_error",
    "tilt_deg",
    "aggregate",
    "parse_sweep",
    "compare",
    "format_table",
    "draw_figures",
    "cli_compare",
]

#: A rotor is saturated when its thrust is within this fraction of f_max of 0 or of f_max.
SATURATION_BAND = 0.01
#: Start of the "deployed" phase (s): the paper's Fig. 9/11 judge pair distances after take-off.
DEPLOY_TIME = 20.0
#: |u_obstacle| or |u_collision| above this (m/s^2) marks an avoidance sample.
AVOID_EPS = 1e-6
#: Drones within this height (m) above their resting height are treated as on the ground
#: (ground contact forces are not commanded, so they are left out of the tracking RMS).
GROUND_BAND = 0.05

_MODELS = ("full", "point")


# --------------------------------------------------------------------------- helpers
def _arr(log: Mapping[str, Any], key: str) -> np.ndarray | None:
    if key not in log:
        return None
    return np.asarray(log[key])


def _req(log: Mapping[str, Any], key: str, which: str) -> np.ndarray:
    a = _arr(log, key)
    if a is None:
        raise ConfigError(f"{which} log has no {key!r} array (keys: {sorted(log)}): it is not a mjswarm log.npz")
    return a


def _clean(x: Any) -> Any:
    """JSON-safe copy: numpy scalars/arrays to Python, non-finite floats to None."""
    if isinstance(x, Mapping):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, (np.bool_, bool)):
        return bool(x)
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        f = float(x)
        return f if math.isfinite(f) else None
    return x


def _trapz(y: np.ndarray, t: np.ndarray, axis: int = 0) -> np.ndarray:
    fn = getattr(np, "trapezoid", None) or getattr(np, "trapz")
    return fn(y, t, axis=axis)


def _rms(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


# --------------------------------------------------------------------------- series
def deviation_series(full_log: Mapping[str, Any], point_log: Mapping[str, Any]) -> np.ndarray:
    """(T, N) distance |p_i^full(t) - p_i^point(t)| between the models at the shared log times."""
    pf, pp = _req(full_log, "pos", "full"), _req(point_log, "pos", "point")
    tf, tp = _req(full_log, "t", "full"), _req(point_log, "t", "point")
    if pf.shape[1:] != pp.shape[1:]:
        raise ConfigError(f"full log has {pf.shape[1]} drones, point log {pp.shape[1]}: compare runs of one scenario")
    T = min(len(tf), len(tp))
    if T == 0:
        raise ConfigError("empty log: the runs recorded no samples")
    if not np.allclose(tf[:T], tp[:T], atol=1e-6):
        raise ConfigError("full and point logs are sampled at different times: run both with one log_rate_hz")
    return np.linalg.norm(pf[:T] - pp[:T], axis=-1)


def pair_distance_series(pos: np.ndarray) -> np.ndarray:
    """(T, P) centre-to-centre distances of the P = N(N-1)/2 pairs (Eq. 4's ||p_ij||)."""
    pos = np.asarray(pos, dtype=float)
    n = pos.shape[1]
    i, j = np.triu_indices(n, k=1)
    if len(i) == 0:
        return np.full((pos.shape[0], 0), np.inf)
    return np.linalg.norm(pos[:, i] - pos[:, j], axis=-1)


def obstacle_clearance_series(pos: np.ndarray, obstacle_pos: np.ndarray | None, obstacles: Sequence,
                              cage_radius: float, t: np.ndarray | None = None) -> np.ndarray:
    """(T, N, K) surface-to-surface clearance between each UAV's cage sphere and each
    obstacle (sphere: |p - c| - R; vertical cylinder of height h: distance to the finite
    cylinder), using the logged obstacle centres. Negative means overlap."""
    pos = np.asarray(pos, dtype=float)
    T, N = pos.shape[:2]
    K = len(obstacles)
    if K == 0:
        return np.full((T, N, 0), np.inf)
    if obstacle_pos is None or np.asarray(obstacle_pos).shape[1:] != (K, 3):
        if t is None:
            raise ConfigError(f"the log has no obstacle_pos of shape (T, {K}, 3) and no times to rebuild it from")
        from .model.specs import obstacle_positions

        # not logged: rebuild the centres from the specs (piecewise-constant velocity)
        obstacle_pos = np.stack([obstacle_positions(tuple(obstacles), tk) for tk in np.asarray(t, float)])
    return obstacle_distance(pos, np.asarray(obstacle_pos, dtype=float)[:T],
                             [o.shape == "cylinder" for o in obstacles], [o.radius for o in obstacles],
                             [o.height for o in obstacles]) - cage_radius


def building_clearance_series(pos: np.ndarray, buildings: Sequence, cage_radius: float) -> np.ndarray:
    """(T, N, B) clearance between each UAV's cage sphere and each axis-aligned building box."""
    pos = np.asarray(pos, dtype=float)
    T, N = pos.shape[:2]
    if len(buildings) == 0:
        return np.full((T, N, 0), np.inf)
    return box_distance(pos, [b.lo for b in buildings], [b.hi for b in buildings]) - cage_radius


def avoidance_mask(log: Mapping[str, Any], eps: float = AVOID_EPS) -> dict[str, np.ndarray]:
    """Boolean (T,) masks: 'obstacle' where any |u_obstacle_i| > eps, 'collision' where any
    |u_collision_i| > eps (the Eq. 9-10 and obstacle terms of Eq. 27 are acting)."""
    out = {}
    T = len(np.asarray(log["t"]))
    for name in ("obstacle", "collision"):
        a = _arr(log, f"u_{name}")
        out[name] = (np.zeros(T, bool) if a is None
                     else (np.linalg.norm(a.reshape(a.shape[0], -1, 3), axis=-1) > eps).any(axis=1)[:T])
    return out


def tilt_deg(quat: np.ndarray) -> np.ndarray:
    """Tilt (deg) of the body z axis from the world z axis for wxyz quaternions (..., 4):
    cos(tilt) = 1 - 2 (q_x^2 + q_y^2) (the R_33 entry of Eq. 1's rotation matrix)."""
    q = np.asarray(quat, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    c = 1.0 - 2.0 * (q[..., 1] ** 2 + q[..., 2] ** 2)
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def accel_tracking_error(log: Mapping[str, Any], rest_height: float, *,
                         exclude_events: bool = True) -> np.ndarray:
    """|u_i(t_k) - a_i(t_k)| for each log interval [t_k, t_{k+1}] and drone, with the
    measured acceleration a = (v_{k+1} - v_k) / (t_{k+1} - t_k) (forward difference of the
    logged velocity) and u the command held over the interval (zero-order hold: the log
    sample at t_k records the command applied from t_k on). For the point mass of Eq. 2-3
    this is 0 up to round-off; for the rigid body it is the attitude loop's and the motors'
    failure to realise u. Intervals with a drone on the ground (within GROUND_BAND of its
    resting height) or touching something (a contact event inside the interval) are NaN.
    Returns (T-1, N)."""
    t = np.asarray(log["t"], dtype=float)
    v = np.asarray(log["vel"], dtype=float)
    u = np.asarray(log["u"], dtype=float)
    p = np.asarray(log["pos"], dtype=float)
    if len(t) < 2:
        return np.full((0, v.shape[1]), np.nan)
    dt = np.diff(t)
    a = np.diff(v, axis=0) / dt[:, None, None]
    err = np.linalg.norm(u[:-1] - a, axis=-1)
    grounded = p[..., 2] <= rest_height + GROUND_BAND
    bad = grounded[:-1] | grounded[1:]
    et, ea = _arr(log, "event_t"), _arr(log, "event_a")
    if exclude_events and et is not None and ea is not None and len(et):
        k = np.clip(np.searchsorted(t, et, side="right") - 1, 0, len(dt) - 1)
        bad[k, ea.astype(int)] = True
        # the sample after too: a contact's impulse can straddle the boundary
        bad[np.clip(k + 1, 0, len(dt) - 1), ea.astype(int)] = True
    err[bad] = np.nan
    return err


# --------------------------------------------------------------------------- one model
def _episodes(mask: np.ndarray) -> int:
    """Number of rising edges (False -> True, or True at the start) along axis 0, summed."""
    if mask.size == 0:
        return 0
    m = np.asarray(mask, bool)
    start = m[0].sum()
    return int(start + (m[1:] & ~m[:-1]).sum())


def _collisions(log: Mapping[str, Any]) -> dict[str, int]:
    from_kind = {0: "ground", 1: "building", 2: "obstacle", 3: "drone", 4: "other"}
    kinds = _arr(log, "event_kind")
    out = {k: 0 for k in ("drone", "building", "obstacle", "ground", "other")}
    if kinds is not None and kinds.size:
        for code, name in from_kind.items():
            out[name] = int((kinds.astype(int) == code).sum())
    # one drone-drone contact may be reported once per pair; the total counts events as logged
    out["total"] = int(sum(out[k] for k in ("drone", "building", "obstacle", "other")))
    return out


def _summary_scalars(summary: Mapping[str, Any] | None, prefix: str = "") -> dict[str, Any]:
    """Flatten the numeric/bool/str leaves of a run's summary.json (lists of numbers kept)."""
    out: dict[str, Any] = {}
    if not summary:
        return out
    for k, v in summary.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_summary_scalars(v, key + "."))
        elif isinstance(v, (bool, int, float, str, np.floating, np.integer)) or v is None:
            out[key] = v
    return out


def _best_delay(log: Mapping[str, Any], err: np.ndarray, max_delay: float = 0.5) -> tuple[float | None, float | None]:
    t = np.asarray(log["t"], dtype=float)
    if len(t) < 3 or not np.isfinite(err).any():
        return None, None
    dt = np.diff(t)
    a = np.diff(np.asarray(log["vel"], float), axis=0) / dt[:, None, None]        # (T-1, N, 3)
    u = np.asarray(log["u"], float)[:-1]
    valid = np.isfinite(err)
    step = float(np.median(dt))
    best = (None, None)
    for k in range(0, int(round(max_delay / step)) + 1):
        if k >= len(a) - 1:
            break
        e = np.linalg.norm(u[: len(u) - k] - a[k:], axis=-1)[valid[k:] & valid[: len(u) - k]]
        if e.size == 0:
            continue
        r = float(np.sqrt(np.mean(e * e)))
        if best[1] is None or r < best[1] - 1e-12:
            best = (k * step, r)
    return best


def _one_command_per_log_interval(log: Mapping[str, Any], scenario) -> bool:
    t = np.asarray(log["t"], dtype=float)
    lr = _arr(log, "log_rate_hz")
    if lr is not None and np.ndim(lr) == 0 and float(lr) > 0:
        log_rate = float(lr)
    elif len(t) > 1:
        log_rate = 1.0 / float(np.median(np.diff(t)))
    else:
        return True
    ratio = log_rate / float(scenario.control_rate_hz)
    return abs(ratio - round(ratio)) < 1e-6 and round(ratio) >= 1


def _model_metrics(log: Mapping[str, Any], which: str, scenario, airframe: Airframe,
                   summary: Mapping[str, Any] | None, deploy_time: float) -> dict[str, Any]:
    t = _req(log, "t", which).astype(float)
    pos = _req(log, "pos", which).astype(float)
    u = _req(log, "u", which).astype(float)
    T = len(t)
    r_s = float(scenario.gains.r_s)
    cage = float(airframe.collision_radius)
    m: dict[str, Any] = {}

    # pair distances (centres, the paper's Fig. 9/11) and safety violations (< r_s, Eq. 10)
    dpair = pair_distance_series(pos)
    min_pair_t = dpair.min(axis=1) if dpair.shape[1] else np.full(T, np.inf)
    after = t >= deploy_time
    m["min_pair_distance"] = float(min_pair_t.min())
    m["min_pair_distance_after_deploy"] = float(min_pair_t[after].min()) if after.any() else None
    below = dpair < r_s
    m["safety_violations"] = _episodes(below)          # episodes of a pair inside r_s
    m["safety_violation_pair_seconds"] = float(below.sum() * (np.median(np.diff(t)) if T > 1 else 0.0))
    m["min_pair_surface_gap"] = float(min_pair_t.min() - 2 * cage)

    # clearances to obstacles and buildings (surface to surface), from the logged positions
    obs = tuple(getattr(scenario, "obstacles", ()))
    bld = tuple(getattr(scenario, "buildings", ()))
    oc = obstacle_clearance_series(pos, _arr(log, "obstacle_pos"), obs, cage, t)
    bc = building_clearance_series(pos, bld, cage)
    m["min_obstacle_clearance"] = float(oc.min()) if oc.size else None
    m["min_building_clearance"] = float(bc.min()) if bc.size else None
    m["near_misses_obstacle"] = _episodes((oc < r_s - cage).any(axis=1)) if oc.size else 0

    m["collisions"] = _collisions(log)

    # control effort: integral of |u_i|^2 dt (u of Eq. 27), mean over drones and total
    effort = _trapz((u * u).sum(axis=-1), t, axis=0) if T > 1 else np.zeros(pos.shape[1])
    m["control_effort"] = float(np.mean(effort))
    m["control_effort_total"] = float(np.sum(effort))
    m["max_u"] = float(np.linalg.norm(u, axis=-1).max())

    # rotor saturation (full model: rotor controls live in [0, f_max])
    thr = _arr(log, "thrust")
    if which == "full" and thr is not None and thr.size:
        fmax = float(airframe.max_rotor_thrust)
        sat = (thr <= SATURATION_BAND * fmax) | (thr >= (1 - SATURATION_BAND) * fmax)   # (T,N,4)
        # a drone whose four rotors are exactly 0 has not been stepped yet (the t = 0 sample)
        sat &= (thr != 0.0).any(axis=2, keepdims=True)
        m["rotor_saturation_fraction"] = float(sat.any(axis=(1, 2)).mean())
        m["rotor_saturation_fraction_worst_drone"] = float(sat.any(axis=2).mean(axis=0).max())
        m["rotor_saturation_top_fraction"] = float(
            (thr >= (1 - SATURATION_BAND) * fmax).any(axis=(1, 2)).mean())
    else:
        m["rotor_saturation_fraction"] = None
        m["rotor_saturation_fraction_worst_drone"] = None
        m["rotor_saturation_top_fraction"] = None

    q = _arr(log, "quat")
    m["max_tilt_deg"] = float(tilt_deg(q).max()) if q is not None and q.size else None

    # how well u is realised: RMS |u - dv/dt| (point mass: ~0, a pipeline check). Valid only
    # when every log interval holds one command: the control period a whole multiple of
    # the log period (e.g. not for a 50 Hz controller logged at 20 Hz).
    err = accel_tracking_error(log, rest_height=cage + 1e-3)
    if not _one_command_per_log_interval(log, scenario):
        err = np.full_like(err, np.nan)
        m["accel_tracking_note"] = (f"not evaluated: control_rate_hz={scenario.control_rate_hz:g} is not the log "
                                    "rate divided by a whole number, so u changes inside log intervals")
    ok = np.isfinite(err)
    m["accel_tracking_rms"] = _rms(err[ok]) if ok.any() else None
    m["accel_tracking_max"] = float(err[ok].max()) if ok.any() else None
    # effective lag of the realised acceleration behind u: the shift (whole log samples,
    # up to 0.5 s) minimising the RMS of u(t - delay) - dv/dt(t)
    m["accel_best_delay_s"], m["accel_tracking_rms_at_best_delay"] = _best_delay(log, err)
    u_mag = np.linalg.norm(u[:-1], axis=-1)[ok] if T > 1 else np.zeros(0)
    m["u_rms"] = _rms(u_mag) if u_mag.size else None

    # formation error |p_i - target_i| after deployment (Eq. 8's tracking)
    tg = _arr(log, "targets")
    if tg is not None and tg.shape == pos.shape and after.any():
        fe = np.linalg.norm(pos[after] - tg[after], axis=-1)
        m["formation_error_rms"] = _rms(fe)
    else:
        m["formation_error_rms"] = None

    # time to clear the buildings: first time the last UAV is past the buildings' far end
    if bld:
        x_max = max(b.hi[0] for b in bld)
        past = pos[..., 0].min(axis=1) > x_max
        m["time_to_clear"] = float(t[np.argmax(past)]) if past.any() else None
    else:
        m["time_to_clear"] = None

    m["summary"] = _clean(_summary_scalars(summary))
    return m


# --------------------------------------------------------------------------- both
def compare_logs(full_log: Mapping[str, Any], point_log: Mapping[str, Any], scenario, airframe: Airframe | None = None,
                 *, full_summary: Mapping[str, Any] | None = None, point_summary: Mapping[str, Any] | None = None,
                 deploy_time: float = DEPLOY_TIME) -> dict[str, Any]:
    """Compare one full-dynamics log with one point-mass log of the same scenario and seed.

    Both logs are dicts of arrays with the ``log.npz`` keys of docs/architecture.md and
    share their sample times ``t``. ``full_summary``/``point_summary`` (the runs'
    summary.json) are copied under ``<model>.summary`` when given. Returns a JSON-safe dict::

        deviation: rms, max, t_of_max, rms_per_drone, max_per_drone, rms_xyz, final_mean,
                   rms_calm, rms_avoiding, max_calm, max_avoiding, avoiding_fraction
        full / point: min_pair_distance(_after_deploy), safety_violations, min_*_clearance,
                   collisions{drone,building,obstacle,ground,other,total}, control_effort,
                   rotor_saturation_fraction (full only), max_tilt_deg, accel_tracking_rms,
                   formation_error_rms, time_to_clear, summary
        difference: full minus point for the scalars that both have
    """
    airframe = airframe if airframe is not None else scenario.drones.airframe
    dev = deviation_series(full_log, point_log)                        # (T, N)
    T = dev.shape[0]
    t = np.asarray(full_log["t"], dtype=float)[:T]
    flog = {k: (np.asarray(v)[:T] if np.ndim(v) and np.shape(v)[0] == len(full_log["t"]) and not k.startswith("event")
                else v) for k, v in full_log.items()}
    plog = {k: (np.asarray(v)[:T] if np.ndim(v) and np.shape(v)[0] == len(point_log["t"]) and not k.startswith("event")
                else v) for k, v in point_log.items()}
    mf, mp = avoidance_mask(flog), avoidance_mask(plog)
    avoiding = mf["obstacle"] | mf["collision"] | mp["obstacle"] | mp["collision"]
    dxyz = np.asarray(flog["pos"], float) - np.asarray(plog["pos"], float)
    d: dict[str, Any] = {
        "rms": _rms(dev),
        "max": float(dev.max()),
        "t_of_max": float(t[np.unravel_index(np.argmax(dev), dev.shape)[0]]),
        "drone_of_max": int(np.unravel_index(np.argmax(dev), dev.shape)[1]),
        "rms_per_drone": [float(x) for x in np.sqrt(np.mean(dev ** 2, axis=0))],
        "max_per_drone": [float(x) for x in dev.max(axis=0)],
        "rms_xyz": [float(x) for x in np.sqrt(np.mean(dxyz ** 2, axis=(0, 1)))],
        "final_mean": float(dev[-1].mean()),
        "avoiding_fraction": float(avoiding.mean()),
        "rms_calm": _rms(dev[~avoiding]) if (~avoiding).any() else None,
        "max_calm": float(dev[~avoiding].max()) if (~avoiding).any() else None,
        "rms_avoiding": _rms(dev[avoiding]) if avoiding.any() else None,
        "max_avoiding": float(dev[avoiding].max()) if avoiding.any() else None,
    }
    out = {
        "deviation": d,
        "full": _model_metrics(flog, "full", scenario, airframe, full_summary, deploy_time),
        "point": _model_metrics(plog, "point", scenario, airframe, point_summary, deploy_time),
        "samples": int(T),
        "duration": float(t[-1] - t[0]) if T else 0.0,
    }
    diff = {}
    for k, v in out["full"].items():
        w = out["point"].get(k)
        if isinstance(v, (int, float)) and isinstance(w, (int, float)) and not isinstance(v, bool):
            diff[k] = float(v - w)
    diff["collisions_total"] = out["full"]["collisions"]["total"] - out["point"]["collisions"]["total"]
    out["difference"] = diff
    return _clean(out)


# --------------------------------------------------------------------------- aggregate
def _flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, float]:
    out: dict[str, float] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out.update(_flatten(v, key + "."))
        elif isinstance(v, bool):
            out[key] = float(v)
        elif isinstance(v, (int, float)):
            out[key] = float(v)
    return out


def aggregate(per_seed: Sequence[Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """Mean/min/max over seeds of every scalar leaf of :func:`compare_logs` results
    (dotted keys, e.g. ``deviation.rms``, ``full.collisions.total``); ``n`` counts the
    seeds where the value is defined (e.g. time_to_clear is None when never cleared)."""
    flats = [_flatten(r) for r in per_seed]
    keys: list[str] = []
    for f in flats:
        keys += [k for k in f if k not in keys]
    agg = {}
    for k in keys:
        vals = np.array([f[k] for f in flats if k in f and f[k] is not None and math.isfinite(f[k])])
        agg[k] = ({"mean": float(vals.mean()), "min": float(vals.min()), "max": float(vals.max()), "n": int(len(vals))}
                  if len(vals) else {"mean": None, "min": None, "max": None, "n": 0})
    return agg


# --------------------------------------------------------------------------- runs
def parse_sweep(items: Iterable[str] | Mapping[str, Sequence] | None) -> list[tuple[str, list[str]]]:
    """``["control_rate_hz=5,10,20", "drones.airframe.motor_tau=0.02,0.1"]`` (or a mapping
    key -> values) to ``[(key, [values as strings])]``. One key is swept at a time, the
    other fields keep the scenario's values."""
    if not items:
        return []
    if isinstance(items, Mapping):
        return [(str(k), [str(v) for v in vs]) for k, vs in items.items()]
    out = []
    for it in items:
        if "=" not in it:
            raise ConfigError(f"--sweep {it!r}: expected KEY=V1,V2,... e.g. control_rate_hz=5,10,20,50")
        key, vals = it.split("=", 1)
        key = key.strip()
        values = [v.strip() for v in vals.split(",") if v.strip()]
        if not key or not values:
            raise ConfigError(f"--sweep {it!r}: expected KEY=V1,V2,... with at least one value")
        out.append((key, values))
    return out


#: airframe fields the point mass of Eq. 2-3 never reads (no attitude loop, no rotors):
#: point runs that differ only in these are the same run, simulated once per comparison.
POINT_IGNORES = ("motor_tau", "max_rotor_thrust", "yaw_moment_coef", "inertia")


def _run_key(scenario, dynamics: str) -> str:
    return f"{dynamics}\n{scenario!r}"


def _point_key(scenario) -> str:
    """The scenario without what the point mass never reads (POINT_IGNORES, the attitude loop)."""
    from .scenario import scenario_to_dict

    d = scenario_to_dict(scenario)
    d.pop("attitude", None)
    for name in POINT_IGNORES:
        d["drones"]["airframe"].pop(name, None)
    return f"point\n{json.dumps(d, sort_keys=True)}"


def _run_one(scenario, dynamics: str, run_dir: Path, progress: bool, reuse: bool,
             cache: dict[str, Path] | None = None) -> None:
    """sim.run into run_dir, unless run_dir already holds this exact run (scenario repr
    stored in compare-key.txt), so an interrupted comparison resumes where it stopped.
    Point runs equal up to POINT_IGNORES are copied from ``cache`` instead of re-simulated."""
    import shutil

    key_file = run_dir / "compare-key.txt"
    key = _run_key(scenario, dynamics)
    if reuse and key_file.exists() and (run_dir / "log.npz").exists() and key_file.read_text() == key:
        if cache is not None and dynamics == "point":
            cache.setdefault(_point_key(scenario), run_dir)
        return
    run_dir.mkdir(parents=True, exist_ok=True)
    if key_file.exists():
        key_file.unlink()
    pkey = _point_key(scenario) if dynamics == "point" else None
    src = cache.get(pkey) if cache is not None and pkey is not None else None
    if src is not None and (src / "log.npz").exists() and src.resolve() != run_dir.resolve():
        for name in ("log.npz", "summary.json"):
            if (src / name).exists():
                shutil.copyfile(src / name, run_dir / name)
        (run_dir / "copied-from.txt").write_text(str(src))
    else:
        from . import sim

        sim.run(scenario, dynamics=dynamics, out_dir=str(run_dir), progress=progress)
    key_file.write_text(key)
    if cache is not None and pkey is not None:
        cache.setdefault(pkey, run_dir)


_TABLE_ROWS = [
    ("deviation |p_full - p_point| RMS (m)", "deviation.rms"),
    ("deviation max (m)", "deviation.max"),
    ("deviation RMS calm / avoiding (m)", ("deviation.rms_calm", "deviation.rms_avoiding")),
    ("min pair distance, log (m)", "{m}.min_pair_distance"),
    ("min pair distance, every step (m)", "{m}.summary.min_pair_distance_m"),
    ("min pair distance t>=20 s (m)", "{m}.min_pair_distance_after_deploy"),
    ("safety violations (<r_s episodes)", "{m}.safety_violations"),
    ("  summary: pair-samples < r_s", "{m}.summary.safety_violations"),
    ("min obstacle clearance, log (m)", "{m}.min_obstacle_clearance"),
    ("min obstacle clearance, every step (m)", "{m}.summary.min_obstacle_clearance_m"),
    ("min building clearance (m)", "{m}.min_building_clearance"),
    ("collisions (contacts, no ground)", "{m}.collisions.total"),
    ("control effort int|u|^2 dt", "{m}.control_effort"),
    ("rotor saturation (time frac.)", "{m}.rotor_saturation_fraction"),
    ("max tilt (deg)", "{m}.max_tilt_deg"),
    ("|u - dv/dt| RMS (m/s^2)", "{m}.accel_tracking_rms"),
    ("  best delay (s) / RMS there", ("{m}.accel_best_delay_s", "{m}.accel_tracking_rms_at_best_delay")),
    ("formation error RMS (m)", "{m}.formation_error_rms"),
    ("time to clear buildings (s)", "{m}.time_to_clear"),
]


def _fmt_stat(s: Mapping[str, Any] | None, nseeds: int) -> str:
    if not s or s.get("mean") is None:
        return "-"
    mean, lo, hi = s["mean"], s["min"], s["max"]
    f = (lambda x: f"{x:.3g}") if max(abs(mean), abs(lo), abs(hi)) < 1000 else (lambda x: f"{x:.0f}")
    txt = f(mean) if nseeds == 1 or lo == hi else f"{f(mean)} [{f(lo)}, {f(hi)}]"
    if s.get("n", nseeds) < nseeds:
        txt += f" ({s['n']}/{nseeds})"
    return txt


def format_table(agg: Mapping[str, Mapping[str, Any]], nseeds: int, title: str = "", *,
                 markdown: bool = False) -> str:
    """A plain-text (or Markdown) table of aggregated metrics: mean [min, max] over seeds, full | point."""
    rows = [("metric", "full", "point")]
    for label, key in _TABLE_ROWS:
        if isinstance(key, tuple) and "{m}" in key[0]:
            cells = [" / ".join(_fmt_stat(agg.get(k.format(m=m)), nseeds) for k in key) for m in ("full", "point")]
            rows.append((label, *cells))
        elif isinstance(key, tuple):
            a, b = (_fmt_stat(agg.get(k), nseeds) for k in key)
            rows.append((label, f"{a} / {b}", ""))
        elif "{m}" in key:
            rows.append((label, _fmt_stat(agg.get(key.format(m="full")), nseeds),
                         _fmt_stat(agg.get(key.format(m="point")), nseeds)))
        else:
            rows.append((label, _fmt_stat(agg.get(key), nseeds), ""))
    if markdown:
        return _markdown(rows, title)
    w = [max(len(r[i]) for r in rows) for i in range(3)]
    lines = [title] if title else []
    for k, r in enumerate(rows):
        lines.append(f"{r[0]:<{w[0]}}  {r[1]:<{w[1]}}  {r[2]:<{w[2]}}".rstrip())
        if k == 0:
            lines.append("-" * (sum(w) + 4))
    return "\n".join(lines)


_SWEEP_COLS = [
    ("dev RMS", "deviation.rms"), ("dev max", "deviation.max"),
    ("minpair F", "full.min_pair_distance_after_deploy"), ("minpair P", "point.min_pair_distance_after_deploy"),
    ("coll F", "full.collisions.total"), ("coll P", "point.collisions.total"),
    ("gnd F", "full.collisions.ground"), ("gnd P", "point.collisions.ground"),
    ("viol F", "full.safety_violations"), ("viol P", "point.safety_violations"),
    ("obsclr F", "full.min_obstacle_clearance"), ("obsclr P", "point.min_obstacle_clearance"),
    ("sat F", "full.rotor_saturation_fraction"),
    ("tilt F", "full.max_tilt_deg"), ("track F", "full.accel_tracking_rms"), ("track P", "point.accel_tracking_rms"),
    ("clear F", "full.time_to_clear"), ("clear P", "point.time_to_clear"),
]


def _markdown(rows: Sequence[Sequence[str]], title: str = "") -> str:
    esc = [[c.replace("|", "\\|") for c in r] for r in rows]
    lines = [f"**{title}**", ""] if title else []
    lines.append("| " + " | ".join(esc[0]) + " |")
    lines.append("|" + "---|" * len(esc[0]))
    lines += ["| " + " | ".join(r) + " |" for r in esc[1:]]
    return "\n".join(lines)


def format_sweep_table(key: str, cases: Sequence[Mapping[str, Any]], *, markdown: bool = False) -> str:
    """One row per sweep value: mean over seeds of the key metrics (F = full, P = point)."""
    rows = [(key,) + tuple(c for c, _ in _SWEEP_COLS)]
    for c in cases:
        agg = c["aggregate"]
        vals = []
        for _, k in _SWEEP_COLS:
            s = agg.get(k)
            vals.append("-" if not s or s.get("mean") is None else f"{s['mean']:.3g}")
        rows.append((str(c["value"]),) + tuple(vals))
    if markdown:
        return _markdown(rows)
    w = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = []
    for k, r in enumerate(rows):
        lines.append("  ".join(f"{x:>{w[i]}}" for i, x in enumerate(r)))
        if k == 0:
            lines.append("-" * (sum(w) + 2 * (len(w) - 1)))
    return "\n".join(lines)


def _case(base, overrides: list[str], seeds: Sequence[int], case_dir: Path, *, figures: bool, video: bool,
          progress: bool, reuse: bool, log=print, video_kw: Mapping[str, Any] | None = None,
          cache: dict[str, Path] | None = None) -> dict[str, Any]:
    from .scenario import apply_overrides

    sc = apply_overrides(base, overrides) if overrides else base
    per_seed = {}
    for seed in seeds:
        sc_s = dataclasses.replace(sc, seed=int(seed))
        seed_dir = case_dir / f"seed{seed}"
        dirs = {m: seed_dir / m for m in _MODELS}
        t0 = time.time()
        errors = {}
        for m in _MODELS:
            try:
                _run_one(sc_s, m, dirs[m], progress, reuse, cache)
            except SimulationError as exc:
                # MuJoCo gave up (e.g. a rigid body that lost its attitude): the run wrote the
                # log up to the failure; compare the common part and say so
                errors[m] = str(exc)
                log(f"  {' '.join(overrides) or 'base'} seed {seed}: {m} run failed: {exc}")
                if not (dirs[m] / "log.npz").exists():
                    raise
        runs = {m: load_run(dirs[m]) for m in _MODELS}
        res = compare_logs(runs["full"].log, runs["point"].log, sc_s, sc_s.drones.airframe,
                           full_summary=runs["full"].summary or None, point_summary=runs["point"].summary or None)
        res["run_dirs"] = {m: str(dirs[m]) for m in _MODELS}
        if errors:
            res["errors"] = errors
        per_seed[str(seed)] = res
        (seed_dir / "comparison.json").write_text(json.dumps(res, indent=1))
        if figures:
            draw_figures(runs["full"].log, runs["point"].log, sc_s, seed_dir / "figures")
        if video:
            from .render import render_runs

            kw = {"progress": progress, **dict(video_kw or {})}
            render_runs([str(dirs["full"]), str(dirs["point"])], str(seed_dir / "full-vs-point.mp4"),
                        labels=["full", "point"], **kw)
            res["video"] = str(seed_dir / "full-vs-point.mp4")
        log(f"  {' '.join(overrides) or 'base'} seed {seed}: deviation RMS {res['deviation']['rms']:.3f} m, "
            f"max {res['deviation']['max']:.3f} m; collisions full {res['full']['collisions']['total']}, "
            f"point {res['point']['collisions']['total']} ({time.time() - t0:.0f} s)")
    return {"overrides": list(overrides), "per_seed": per_seed,
            "aggregate": aggregate(list(per_seed.values()))}


def compare(scenario, seeds: Sequence[int] = (0,), out_dir: str | Path | None = None,
            sweep: Iterable[str] | Mapping[str, Sequence] | None = None, video: bool = False,
            figures: bool = False, progress: bool = True, *, reuse: bool = True,
            quiet: bool = False, video_kw: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Run ``scenario`` (a Scenario, built-in name or path) with both dynamics on each seed,
    compare the logs (:func:`compare_logs`) and write ``OUT/comparison.json``.

    Without ``sweep``: one case, runs in ``OUT/seedS/{full,point}``. With ``sweep``
    (``["KEY=V1,V2,..."]``, one key at a time via :func:`mjswarm.scenario.apply_overrides`):
    one case per value, runs in ``OUT/KEY=VALUE/seedS/{full,point}``. ``figures`` draws
    the comparison PNGs into ``.../seedS/figures``; ``video`` renders
    ``.../seedS/full-vs-point.mp4`` (full | point) through :func:`mjswarm.render.render_runs`.
    ``video_kw`` goes to render_runs (cameras, size, fps, speed, workers, ...).
    Runs already present with the same scenario are reused unless ``reuse=False``.
    Returns the comparison.json content and prints the table(s) unless ``quiet``.
    """
    base = load_scenario(scenario)
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ConfigError("compare needs at least one seed (--seeds 0 1 2 ...)")
    out = Path(out_dir) if out_dir is not None else Path("runs") / f"compare-{base.name}"
    out.mkdir(parents=True, exist_ok=True)
    say = (lambda *a: None) if quiet else (lambda *a: print(*a, file=sys.stderr, flush=True))
    sweeps = parse_sweep(sweep)
    cache: dict[str, Path] = {}
    result: dict[str, Any] = {"scenario": base.name, "seeds": seeds, "duration": base.duration,
                              "saturation_band": SATURATION_BAND, "deploy_time": DEPLOY_TIME}
    if not sweeps:
        case = _case(base, [], seeds, out, figures=figures, video=video, progress=progress, reuse=reuse, log=say,
                     video_kw=video_kw, cache=cache)
        result.update(case)
        tables = [format_table(case["aggregate"], len(seeds),
                               f"{base.name}: full 6-DOF vs point mass, {len(seeds)} seed(s)")]
    else:
        result["sweeps"] = {}
        tables = []
        for key, values in sweeps:
            cases = []
            for v in values:
                case = _case(base, [f"{key}={v}"], seeds, out / f"{key}={v}", figures=figures, video=video,
                             progress=progress, reuse=reuse, log=say, video_kw=video_kw,
                             cache=cache)
                case["value"] = v
                cases.append(case)
            result["sweeps"][key] = cases
            tables.append(f"{base.name}: sweep {key}, mean over {len(seeds)} seed(s) (F full, P point)\n"
                          + format_sweep_table(key, cases))
    result = _clean(result)
    (out / "comparison.json").write_text(json.dumps(result, indent=1))
    if not quiet:
        print("\n\n".join(tables))
        print(f"\nwrote {out / 'comparison.json'}")
    return result


# --------------------------------------------------------------------------- figures
def draw_figures(full_log: Mapping[str, Any], point_log: Mapping[str, Any], scenario, out_dir: str | Path,
                 fmt: str = "png") -> list[Path]:
    """Comparison figures (matplotlib Agg): ``trajectories`` (top view, both overlaid, with
    buildings and obstacles), ``deviation`` (|p^full - p^point| against time, mean and max
    over drones, avoidance spans shaded), ``distances`` (minimum pair distance of each
    model against time with r_s and the cage contact distance, plus minimum obstacle and
    building clearance). Returns the files written."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        from matplotlib.patches import Circle, Rectangle
    except ImportError as exc:  # pragma: no cover
        raise MjSwarmError("figures need matplotlib: pip install -e '.[plots]'") from exc
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    dev = deviation_series(full_log, point_log)
    T = dev.shape[0]
    t = np.asarray(full_log["t"], float)[:T]
    pf, pp = np.asarray(full_log["pos"], float)[:T], np.asarray(point_log["pos"], float)[:T]
    cage = scenario.drones.airframe.collision_radius
    files = []

    # 1. trajectories, top view
    fig, ax = plt.subplots(figsize=(11, 4.5))
    for b in scenario.buildings:
        ax.add_patch(Rectangle(b.lo[:2], b.hi[0] - b.lo[0], b.hi[1] - b.lo[1], color="0.75", zorder=0))
    opos = _arr(full_log, "obstacle_pos")
    for k, o in enumerate(scenario.obstacles):
        c0 = opos[0, k] if opos is not None and opos.ndim == 3 and opos.shape[1] > k else o.center
        ax.add_patch(Circle(c0[:2], o.radius, color="tab:red", alpha=0.4, zorder=1))
        if opos is not None and opos.ndim == 3 and opos.shape[1] > k and o.moving:
            ax.plot(opos[:T, k, 0], opos[:T, k, 1], color="tab:red", lw=0.8, ls=":")
    cols = plt.cm.tab20(np.linspace(0, 1, max(pf.shape[1], 2)))
    for i in range(pf.shape[1]):
        ax.plot(pf[:, i, 0], pf[:, i, 1], color=cols[i], lw=1.0, label="full" if i == 0 else None)
        ax.plot(pp[:, i, 0], pp[:, i, 1], color=cols[i], lw=1.0, ls="--", label="point" if i == 0 else None)
    ax.set_xlabel("x (m)"), ax.set_ylabel("y (m)"), ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"{scenario.name}: trajectories, full 6-DOF (solid) vs point mass (dashed), seed {scenario.seed}")
    ax.legend(loc="upper left")
    fig.tight_layout()
    files.append(out / f"trajectories.{fmt}")
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)

    # 2. deviation against time with avoidance events
    mf, mp = avoidance_mask({**full_log, "t": t}), avoidance_mask({**point_log, "t": t})
    fig, ax = plt.subplots(figsize=(10, 4))
    ax.plot(t, dev.mean(axis=1), color="k", label="mean over UAVs")
    ax.plot(t, dev.max(axis=1), color="tab:blue", label="max over UAVs")

    def spans(mask, color, label):
        m = np.asarray(mask[:T], bool)
        if not m.any():
            return
        edges = np.flatnonzero(np.diff(np.r_[0, m.astype(int), 0]))
        for k, (a, b) in enumerate(zip(edges[::2], edges[1::2])):
            ax.axvspan(t[a], t[min(b, T - 1)], color=color, alpha=0.2, lw=0, label=label if k == 0 else None)

    spans(mf["obstacle"] | mp["obstacle"], "tab:orange", "obstacle avoidance active")
    spans(mf["collision"] | mp["collision"], "tab:red", "collision avoidance active")
    et = _arr(full_log, "event_t")
    if et is not None and len(et):
        ax.plot(et, np.zeros_like(et, dtype=float), "rx", ms=8, label="contact (full)")
    ax.set_xlabel("t (s)"), ax.set_ylabel("|p_full - p_point| (m)")
    ax.set_title("deviation between the models")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    files.append(out / f"deviation.{fmt}")
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)

    # 3. distances of both
    fig, axs = plt.subplots(2, 1, figsize=(10, 6), sharex=True)
    for pos, log, ls, name in ((pf, full_log, "-", "full"), (pp, point_log, "--", "point")):
        dp = pair_distance_series(pos)
        if dp.shape[1]:
            axs[0].plot(t, dp.min(axis=1), ls=ls, label=f"{name}: min pair distance")
        oc = obstacle_clearance_series(pos, _arr(log, "obstacle_pos"), scenario.obstacles, cage, t)
        if oc.size:
            axs[1].plot(t, oc.min(axis=(1, 2)), ls=ls, color="tab:red", label=f"{name}: obstacle clearance")
        bc = building_clearance_series(pos, scenario.buildings, cage)
        if bc.size:
            axs[1].plot(t, bc.min(axis=(1, 2)), ls=ls, color="0.4", label=f"{name}: building clearance")
    axs[0].axhline(scenario.gains.r_s, color="tab:orange", lw=0.8, label="r_s")
    axs[0].axhline(2 * cage, color="tab:red", lw=0.8, label="cage contact (2 r_cage)")
    axs[0].set_ylabel("centre distance (m)")
    axs[0].legend(fontsize=8)
    axs[1].axhline(0.0, color="tab:red", lw=0.8)
    lows = [float(np.min(ln.get_ydata())) for ln in axs[1].lines if len(ln.get_ydata()) > 2]
    if lows:
        axs[1].set_ylim(min(-0.2, min(lows) - 0.2), max(3.0, 2 * max(scenario.gains.r_s, 0.5)))
    axs[1].set_ylabel("surface clearance (m)"), axs[1].set_xlabel("t (s)")
    if axs[1].lines[1:]:
        axs[1].legend(fontsize=8)
    axs[0].set_title("distances: full 6-DOF (solid) vs point mass (dashed)")
    fig.tight_layout()
    files.append(out / f"distances.{fmt}")
    fig.savefig(files[-1], dpi=120)
    plt.close(fig)
    return files


# --------------------------------------------------------------------------- CLI
def cli_compare(args) -> int:
    """``mjswarm compare SCENARIO [--seeds ...] [--out DIR] [--sweep KEY=V1,V2,...]``."""
    from .scenario import apply_overrides

    sc = load_scenario(args.scenario)
    overrides = list(getattr(args, "overrides", []) or [])
    if overrides:
        sc = apply_overrides(sc, overrides)
    if getattr(args, "duration", None) is not None:
        sc = apply_overrides(sc, [f"duration={args.duration}"])
    seeds = list(args.seeds)
    if getattr(args, "seed", None) is not None:
        seeds = [args.seed] if seeds == [0] else seeds
    out = args.out or str(Path("runs") / f"compare-{sc.name}")
    compare(sc, seeds, out, sweep=args.sweep, video=args.video, figures=args.figures,
            progress=not args.quiet)
    return 0
