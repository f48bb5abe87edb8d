"""Tests of ``mjswarm compare``: the analysis on synthetic logs whose answers are known in
closed form, and (once the simulator is present) the two dynamics on a calm deployment."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from mjswarm import compare as C
from mjswarm.model.airframe import Airframe
from mjswarm.model.specs import BuildingSpec, ObstacleSpec
from mjswarm.scenario import Scenario, DroneParams

AF = Airframe()
CAGE = AF.collision_radius
REST = CAGE + 1e-3


def _point_log(u_fn, n=3, T=201, dt=0.05, p0=None, lag=0.0):
    """Exact integration of p' = v, v' = a with a zero-order-hold command u_k on each
    log interval (the point mass of Eq. 2-3). With ``lag`` > 0 the realised acceleration
    is a first-order lag of u (a stand-in for the attitude loop), integrated finely."""
    t = np.arange(T) * dt
    u = np.stack([u_fn(tk) for tk in t])                       # (T, n, 3)
    p = np.zeros((T, n, 3))
    v = np.zeros((T, n, 3))
    p[0] = p0 if p0 is not None else np.c_[np.arange(n) * 3.0, np.zeros(n), np.full(n, 5.0)]
    a = np.zeros((n, 3)) if lag > 0 else None
    sub = 50
    for k in range(T - 1):
        if lag > 0:
            pk, vk = p[k].copy(), v[k].copy()
            h = dt / sub
            for _ in range(sub):
                a = a + h / lag * (u[k] - a)
                vk = vk + h * a
                pk = pk + h * vk
            p[k + 1], v[k + 1] = pk, vk
        else:
            v[k + 1] = v[k] + dt * u[k]
            p[k + 1] = p[k] + dt * v[k] + 0.5 * dt * dt * u[k]
    quat = np.zeros((T, n, 4))
    quat[..., 0] = 1.0
    z3 = np.zeros((T, n, 3))
    return {
        "t": t, "pos": p, "vel": v, "quat": quat, "u": u, "u_formation": u.copy(),
        "u_collision": z3.copy(), "u_obstacle": z3.copy(),
        "thrust": np.full((T, n, 4), AF.hover_rotor_thrust), "targets": p.copy(),
        "obstacle_pos": np.zeros((T, 0, 3)), "event_t": np.zeros(0), "event_kind": np.zeros(0, int),
        "event_a": np.zeros(0, int), "event_b": np.zeros(0, int),
    }


def _sc(**kw):
    return Scenario(drones=DroneParams(count=kw.pop("count", 3)), **kw)


def _wave(tk, n=3):
    return np.tile([math.sin(0.7 * tk), 0.5 * math.cos(0.3 * tk), 0.2], (n, 1))


# ------------------------------------------------------------------ analysis, synthetic
def test_identical_logs_have_zero_deviation_and_offset_is_measured():
    a = _point_log(_wave)
    r = C.compare_logs(a, a, _sc(), AF)
    assert r["deviation"]["rms"] == 0.0 and r["deviation"]["max"] == 0.0
    b = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in a.items()}
    b["pos"][100:, 1, 0] += 0.4                        # drone 1 off by 0.4 m for the second half
    r = C.compare_logs(b, a, _sc(), AF)
    T = len(a["t"])
    assert r["deviation"]["max"] == pytest.approx(0.4)
    assert r["deviation"]["drone_of_max"] == 1
    assert r["deviation"]["max_per_drone"] == pytest.approx([0.0, 0.4, 0.0])
    assert r["deviation"]["rms_per_drone"][1] == pytest.approx(0.4 * math.sqrt((T - 100) / T))
    assert r["deviation"]["rms"] == pytest.approx(0.4 * math.sqrt((T - 100) / (3 * T)))
    assert r["deviation"]["rms_xyz"][1:] == [0.0, 0.0]


def test_accel_tracking_is_zero_for_point_mass_and_positive_for_lag():
    exact = _point_log(_wave)
    lagged = _point_log(_wave, lag=0.15)
    r = C.compare_logs(lagged, exact, _sc(), AF)
    assert r["point"]["accel_tracking_rms"] < 1e-9
    assert r["full"]["accel_tracking_rms"] > 0.05
    # the deviation grows with the lag
    r2 = C.compare_logs(_point_log(_wave, lag=0.4), exact, _sc(), AF)
    assert r2["deviation"]["rms"] > 2 * r["deviation"]["rms"] > 0


def test_ground_and_contact_intervals_are_left_out_of_tracking():
    log = _point_log(_wave)
    log["vel"][50, 0] += 3.0                           # a contact impulse on drone 0 ...
    bad = C.accel_tracking_error(log, REST)
    assert np.nanmax(bad[:, 0]) > 10
    log["event_t"] = np.array([log["t"][50] - 0.01])   # ... reported as an event
    log["event_a"] = np.array([0])
    log["event_kind"] = np.array([3])
    err = C.accel_tracking_error(log, REST)
    assert np.isnan(err[49, 0]) and np.isnan(err[50, 0])
    assert np.nanmax(err) < 1e-9
    log["pos"][:10, 2, 2] = REST                       # drone 2 on the ground
    assert np.isnan(C.accel_tracking_error(log, REST)[:10, 2]).all()


def test_tilt_from_quaternion():
    ang = np.radians([0.0, 30.0, 75.0])
    q_x = np.c_[np.cos(ang / 2), np.sin(ang / 2), np.zeros(3), np.zeros(3)]      # roll
    q_y = np.c_[np.cos(ang / 2), np.zeros(3), np.sin(ang / 2), np.zeros(3)]      # pitch
    q_z = np.c_[np.cos(ang / 2), np.zeros(3), np.zeros(3), np.sin(ang / 2)]      # yaw: no tilt
    assert C.tilt_deg(q_x) == pytest.approx([0, 30, 75])
    assert C.tilt_deg(q_y) == pytest.approx([0, 30, 75])
    assert C.tilt_deg(q_z) == pytest.approx([0, 0, 0], abs=1e-6)
    log = _point_log(_wave)
    log["quat"][120, 2] = q_x[1]
    assert C.compare_logs(log, _point_log(_wave), _sc(), AF)["full"]["max_tilt_deg"] == pytest.approx(30)


def test_rotor_saturation_fraction_full_model_only():
    log = _point_log(_wave)
    T = len(log["t"])
    f = AF.max_rotor_thrust
    log["thrust"][10:30, 0, 2] = f * 0.995             # 20 samples at the top
    log["thrust"][25:45, 1, 0] = 0.005 * f             # 20 at the bottom, 5 overlapping in time
    log["thrust"][60:70, 2, 1] = 0.98 * f              # not within 1 %: not saturated
    r = C.compare_logs(log, log, _sc(), AF)
    assert r["full"]["rotor_saturation_fraction"] == pytest.approx(35 / T)
    assert r["full"]["rotor_saturation_fraction_worst_drone"] == pytest.approx(20 / T)
    assert r["full"]["rotor_saturation_top_fraction"] == pytest.approx(20 / T)
    assert r["point"]["rotor_saturation_fraction"] is None


def test_control_effort_is_integral_of_u_squared():
    log = _point_log(lambda tk: np.tile([1.0, 2.0, 0.0], (3, 1)), T=101, dt=0.1)   # 10 s, |u|^2 = 5
    r = C.compare_logs(log, log, _sc(), AF)
    assert r["full"]["control_effort"] == pytest.approx(50.0)
    assert r["full"]["control_effort_total"] == pytest.approx(150.0)


def test_pair_distance_safety_violations_and_clearances():
    T = 40
    t = np.arange(T) * 0.5
    pos = np.zeros((T, 3, 3))
    pos[:, :, 2] = 5.0
    pos[:, 1, 0] = 3.0
    pos[:, 2, 0] = 10.0
    pos[:, 0, 1] = 10.0
    pos[5:8, 1, :2] = [0.0, 10.5]            # drone 1 comes 0.5 m from drone 0 twice
    pos[20:22, 1, :2] = [0.0, 9.2]
    log = _point_log(_wave, T=T)
    log["t"], log["pos"] = t, pos
    log["vel"] = np.zeros_like(pos)
    log["u"] = np.zeros_like(pos)
    obs = (ObstacleSpec("sphere", (10.0, 1.8, 5.0), 1.0), ObstacleSpec("cylinder", (20.0, 0.0, 5.0), 1.0, height=4))
    log["obstacle_pos"] = np.tile(np.array([o.center for o in obs]), (T, 1, 1))
    bld = (BuildingSpec((2.0, -5.0, 0.0), (4.0, -1.0, 20.0)),)
    sc = _sc(obstacles=obs, buildings=bld, duration=20.0)
    m = C.compare_logs(log, log, sc, AF, deploy_time=10.0)["full"]
    assert m["min_pair_distance"] == pytest.approx(0.5)
    assert m["min_pair_distance_after_deploy"] == pytest.approx(0.8)
    assert m["safety_violations"] == 2
    assert m["min_pair_surface_gap"] == pytest.approx(0.5 - 2 * CAGE)
    # drone 2 at (10, 0, 5) is 1.8 m from the sphere centre: clearance 1.8 - 1 - cage
    assert m["min_obstacle_clearance"] == pytest.approx(1.8 - 1.0 - CAGE)
    assert m["near_misses_obstacle"] == 1          # inside r_s of the surface the whole time: one episode
    # building at x in [2, 4], y in [-5, -1]: drone 1 at (3, 0, 5) is 1 m from its face
    assert m["min_building_clearance"] == pytest.approx(1.0 - CAGE)
    # time to clear: the last UAV never passes x = 4 (drone 0 stays at x = 0)
    assert m["time_to_clear"] is None


def test_cylinder_and_box_clearance_geometry():
    cyl = (ObstacleSpec("cylinder", (0.0, 0.0, 5.0), 1.0, height=4.0),)
    p = np.array([[[3.0, 0.0, 5.0], [0.0, 0.0, 10.0], [3.0, 0.0, 11.0], [0.5, 0.0, 5.0]]])
    oc = C.obstacle_clearance_series(p, np.array([[[0.0, 0.0, 5.0]]]), cyl, 0.0)[0, :, 0]
    assert oc == pytest.approx([2.0, 3.0, math.hypot(2.0, 4.0), -0.5])
    box = (BuildingSpec((0.0, 0.0, 0.0), (2.0, 2.0, 2.0)),)
    p = np.array([[[3.0, 1.0, 1.0], [3.0, 3.0, 3.0], [1.0, 1.0, 1.8]]])
    bc = C.building_clearance_series(p, box, 0.1)[0, :, 0]
    assert bc == pytest.approx([0.9, math.sqrt(3) - 0.1, -0.3])


def test_time_to_clear_and_collisions_from_events():
    log = _point_log(lambda tk: np.tile([0.0, 0.0, 0.0], (3, 1)))
    log["pos"][:, :, 0] = np.linspace(0, 20, len(log["t"]))[:, None] + np.array([0.0, 1.0, 2.0])
    log["event_t"] = np.array([1.0, 2.0, 3.0, 4.0])
    log["event_kind"] = np.array([3, 1, 0, 2])
    log["event_a"] = np.array([0, 1, 2, 0])
    log["event_b"] = np.array([1, 0, -1, 3])
    sc = _sc(buildings=(BuildingSpec((5.0, 20.0, 0.0), (10.0, 30.0, 20.0)),))
    m = C.compare_logs(log, log, sc, AF)["full"]
    first = np.flatnonzero(log["pos"][:, 0, 0] > 10.0)[0]
    assert m["time_to_clear"] == pytest.approx(log["t"][first])
    assert m["collisions"] == {"drone": 1, "building": 1, "obstacle": 1, "ground": 1, "other": 0, "total": 3}


def test_deviation_split_by_avoidance_events():
    a = _point_log(_wave)
    b = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in a.items()}
    b["pos"][50:60, 0, 1] += 1.0
    b["u_obstacle"][50:60, 0] = [0.0, 2.0, 0.0]
    r = C.compare_logs(b, a, _sc(), AF)["deviation"]
    assert r["max_avoiding"] == pytest.approx(1.0) and r["max_calm"] == 0.0
    assert r["avoiding_fraction"] == pytest.approx(10 / len(a["t"]))


def test_misaligned_logs_are_refused():
    a = _point_log(_wave)
    b = _point_log(_wave, dt=0.1)
    with pytest.raises(C.ConfigError, match="different times"):
        C.compare_logs(a, b, _sc(), AF)


def test_aggregate_and_sweep_parsing():
    per = [{"deviation": {"rms": 1.0}, "full": {"time_to_clear": None, "collisions": {"total": 2}}},
           {"deviation": {"rms": 3.0}, "full": {"time_to_clear": 80.0, "collisions": {"total": 0}}}]
    agg = C.aggregate(per)
    assert agg["deviation.rms"] == {"mean": 2.0, "min": 1.0, "max": 3.0, "n": 2}
    assert agg["full.collisions.total"]["mean"] == 1.0
    assert agg["full.time_to_clear"] == {"mean": 80.0, "min": 80.0, "max": 80.0, "n": 1}
    assert C.parse_sweep(["control_rate_hz=5,10, 20", "drones.airframe.motor_tau=0.1"]) == [
        ("control_rate_hz", ["5", "10", "20"]), ("drones.airframe.motor_tau", ["0.1"])]
    with pytest.raises(C.ConfigError, match="KEY=V1"):
        C.parse_sweep(["control_rate_hz"])
    text = C.format_table(agg, 2)
    assert "deviation RMS" in text and "2 [1, 3]" in text


def test_figures_are_written(tmp_path):
    a = _point_log(_wave)
    b = _point_log(_wave, lag=0.2)
    b["u_collision"][40:60, 1] = 1.0
    sc = _sc(obstacles=(ObstacleSpec("sphere", (3.0, 2.0, 5.0), 1.0),))
    a["obstacle_pos"] = b["obstacle_pos"] = np.tile([[3.0, 2.0, 5.0]], (len(a["t"]), 1, 1))
    files = C.draw_figures(b, a, sc, tmp_path)
    assert [f.name for f in files] == ["trajectories.png", "deviation.png", "distances.png"]
    for f in files:
        assert f.stat().st_size > 10_000 and f.read_bytes()[:4] == b"\x89PNG"
