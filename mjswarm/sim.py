"""The simulation loop: physics, attitude loop, swarm controller, moving obstacles, metrics, log.

One run (:func:`run`):

* **physics** every ``scenario.timestep`` (MuJoCo ``mj_step`` inside
  :meth:`Dynamics.step`); the **attitude loop** of the full model runs inside the same
  ``Dynamics.step`` every physics step (the point model applies the force m u of Eq. 2-3);
* the **swarm controller** (Eq. 27, :class:`mjswarm.control.swarm.SwarmController`) every
  ``scenario.physics_steps_per_control`` physics steps (default 10 Hz, the paper's
  dt = 0.1 s); its command u is held constant in between (zero-order hold);
* **moving obstacles** (mocap bodies) set to their position at the current time before
  every physics step (inside ``Dynamics.step``, :meth:`World.set_obstacles`);
* **contacts** of every step go to :class:`mjswarm.metrics.ContactTracker` (collision
  events, contact steps), positions to :class:`mjswarm.metrics.KinematicMetrics`.

Deterministic: spawn positions and Lloyd sampling come from ``scenario.seed``
(:func:`mjswarm.scenario.rng_streams`), nothing depends on the wall clock, so the same
seed gives the same ``log.npz`` bit for bit.

Output (``out_dir``, default ``runs/<scenario>-<dynamics>-s<seed>``): ``summary.json`` and
``log.npz`` with the keys of docs/architecture.md, plus ``u_guard`` (the guard part of
``u_obstacle``), ``initial_positions``, ``disable`` and ``log_rate_hz``. Both are rewritten atomically (temp
file + ``os.replace``) every ``flush_every_s`` simulated seconds and at the end, also when
the run is interrupted (Ctrl-C: ``"interrupted": true``) or fails (``"error"``), so a
killed run still leaves a readable log of what it had.
"""
from __future__ import annotations

import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

from .errors import ConfigError
from .metrics import KIND_ORDER, ContactTracker, KinematicMetrics
from .scenario import Scenario, apply_overrides, load_scenario, scenario_json

#: laws of Eq. 27 that --disable switches off (the API also accepts the controller's
#: mjswarm additions "walls" and "guard", see mjswarm.control.swarm)
DISABLE_CHOICES = ("formation", "collision", "obstacle", "walls", "guard")
LOG_KEYS = (
    "t", "pos", "vel", "quat", "u", "u_formation", "u_collision", "u_obstacle", "thrust", "targets",
    "obstacle_pos", "barrier_origin", "event_t", "event_kind", "event_a", "event_b", "cvt_points",
    "assignment", "scenario_json", "dynamics", "seed",
)


@dataclass
class RunResult:
    """What :func:`run` returns: ``summary`` (the dict of summary.json), ``log`` (the arrays
    of log.npz, by key) and ``out_dir`` (where they were written, or None)."""

    summary: dict
    log: dict
    out_dir: Path | None

    def __repr__(self) -> str:
        s = self.summary
        return (f"RunResult({s.get('scenario')!r}, dynamics={s.get('dynamics')!r}, seed={s.get('seed')}, "
                f"collisions={s.get('collisions')}, completed={s.get('completed')}, out_dir={self.out_dir})")


def default_out_dir(scenario: Scenario, dynamics: str) -> Path:
    return Path("runs") / f"{scenario.name}-{dynamics}-s{scenario.seed}"


def _atomic_write(path: Path, write: Callable[[Any], None], mode: str = "wb") -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, mode) as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def write_outputs(out_dir: Path, summary: dict, log: dict, *, compress: bool = False) -> None:
    """Write summary.json and log.npz atomically (the old files stay until the new ones are complete)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    saver = np.savez_compressed if compress else np.savez
    _atomic_write(out_dir / "log.npz", lambda f: saver(f, **log))
    _atomic_write(out_dir / "summary.json", lambda f: json.dump(summary, f, indent=2), mode="w")


def load_run(out_dir) -> RunResult:
    """Read a run directory (finished, interrupted or killed), or its ``log.npz`` itself,
    back into a :class:`RunResult` (``summary`` is {} when summary.json is missing)."""
    p = Path(out_dir)
    out_dir, logf = (p.parent, p) if p.suffix == ".npz" else (p, p / "log.npz")
    summ = out_dir / "summary.json"
    if not logf.is_file():
        raise ConfigError(f"{out_dir} has no log.npz: give a run directory written by `mjswarm run ... --out DIR` "
                          "(it holds log.npz and summary.json)")
    summary = json.loads(summ.read_text()) if summ.is_file() else {}
    with np.load(logf, allow_pickle=False) as z:
        log = {k: z[k] for k in z.files}
    for k in ("t", "pos"):
        if k not in log:
            raise ConfigError(f"{logf} has no {k!r} array; it is not an mjswarm log")
    return RunResult(summary=summary, log=log, out_dir=out_dir)


def _validate_disable(disable: Iterable[str]) -> tuple[str, ...]:
    out = []
    for d in disable or ():
        if d not in DISABLE_CHOICES:
            raise ConfigError(f"disable: {d!r} is not a law of Eq. 27; choose from {', '.join(DISABLE_CHOICES)}")
        if d not in out:
            out.append(d)
    return tuple(out)


def _make_controller(scenario: Scenario, disable: tuple[str, ...], initial_positions: np.ndarray):
    from .control.swarm import SwarmController

    return SwarmController(scenario, disable=disable, seed=scenario.seed, initial_positions=initial_positions)


def run(scenario: "Scenario | str | os.PathLike", dynamics: str = "full", out_dir=None, disable=(),
        progress: bool = True, log_rate_hz: float = 20.0, video=None, *, cameras=None,
        step_callback: Callable[[float, Any, Any], None] | None = None, flush_every_s: float = 10.0,
        thrust_path: str = "actuator", deploy_time: float = 20.0, write: bool = True) -> RunResult:
    """Run one scenario and return its :class:`RunResult`.

    Args:
      scenario: a :class:`Scenario`, a built-in name (``mjswarm list``) or a .toml/.json path.
      dynamics: ``"full"`` (6-DOF rigid body + attitude loop, Eq. 1) or ``"point"`` (Eq. 2-3).
      out_dir: output directory (default ``runs/<scenario>-<dynamics>-s<seed>``).
      disable: laws of Eq. 27 switched off: any of ``formation``, ``collision``, ``obstacle``.
      progress: show a tqdm progress bar (simulated seconds).
      log_rate_hz: log sampling rate; must divide the physics rate.
      video: optional .mp4/.gif path rendered from the log afterwards
        (:func:`mjswarm.render.render_run`), with ``cameras``.
      step_callback: ``f(t, dynamics, control_output)`` called after every controller update
        (tests use it to raise KeyboardInterrupt mid-run).
      flush_every_s: rewrite log.npz and summary.json every this many simulated seconds.
      thrust_path: full model rotor path, ``"actuator"`` or ``"xfrc"`` (see build_world).
      deploy_time: s; formation error and altitude deviation count from here on.
      write: False keeps everything in memory (no files).

    Raises:
      ConfigError for invalid arguments; SimulationError if MuJoCo reports a warning;
      KeyboardInterrupt is re-raised after the partial log and summary are written.
    """
    wall0 = time.perf_counter()
    from .dynamics import make_dynamics
    from .model.world import build_scenario_world

    sc = load_scenario(scenario)
    if dynamics not in ("full", "point"):
        raise ConfigError(f"dynamics must be 'full' or 'point', got {dynamics!r}")
    disable = _validate_disable(disable)
    dt = sc.timestep
    log_every = 1.0 / (log_rate_hz * dt) if log_rate_hz > 0 else 0
    if log_rate_hz <= 0 or abs(log_every - round(log_every)) > 1e-6 or round(log_every) < 1:
        raise ConfigError(f"log_rate_hz={log_rate_hz} must divide the physics rate {1 / dt:g} Hz into whole steps")
    log_every = int(round(log_every))
    k_ctrl = sc.physics_steps_per_control
    n_steps = int(round(sc.duration / dt))
    out = Path(out_dir) if out_dir is not None else default_out_dir(sc, dynamics)
    if not write:
        out = None

    world = build_scenario_world(sc, dynamics=dynamics, thrust_path=thrust_path)
    dyn = make_dynamics(world, attitude_gains=sc.attitude)
    world.check_overlaps(dyn.data)  # a start inside another body is a scenario error, not a collision
    data = dyn.data
    n = world.n_drones
    K = len(sc.obstacles)
    ctrl = _make_controller(sc, disable, world.initial_positions)
    tracker = ContactTracker.for_world(world)
    km = KinematicMetrics(sc, deploy_time=deploy_time)

    T = n_steps // log_every + 1
    f64 = np.float64
    L = {
        "t": np.zeros(T, f64), "pos": np.zeros((T, n, 3), f64), "vel": np.zeros((T, n, 3), f64),
        "quat": np.zeros((T, n, 4), f64), "u": np.zeros((T, n, 3), f64),
        "u_formation": np.zeros((T, n, 3), f64), "u_collision": np.zeros((T, n, 3), f64),
        "u_obstacle": np.zeros((T, n, 3), f64), "u_guard": np.zeros((T, n, 3), f64),
        "thrust": np.zeros((T, n, 4), f64),
        "targets": np.zeros((T, n, 3), f64), "obstacle_pos": np.zeros((T, K, 3), f64),
        "barrier_origin": np.zeros((T, 3), f64),
    }
    static = {
        "cvt_points": np.asarray(ctrl.cvt_points, f64),
        "assignment": np.asarray(ctrl.assignment, np.int64),
        "scenario_json": np.array(scenario_json(sc)),
        "dynamics": np.array(dynamics),
        "seed": np.array(int(sc.seed), np.int64),
        "disable": np.array(list(disable), dtype="U16").reshape(len(disable)),
        "log_rate_hz": np.array(float(log_rate_hz)),
        "initial_positions": np.asarray(world.initial_positions, f64),
    }
    state = {"rows": 0, "step": 0, "interrupted": False, "error": None}
    setup_s = time.perf_counter() - wall0     # world build + Lloyd (Alg. 1) + assignment

    def snapshot() -> tuple[dict, dict]:
        r = state["rows"]
        log = {k: v[:r] for k, v in L.items()}
        log.update(tracker.events())
        log.update(static)
        sim_t = state["step"] * dt
        wall = time.perf_counter() - wall0
        summary = {
            "scenario": sc.name,
            "dynamics": dynamics,
            "seed": int(sc.seed),
            "drones": n,
            "mode": sc.mode,
            "disable": list(disable),
            "sim_time_s": round(sim_t, 9),
            "duration_s": sc.duration,
            "wall_time_s": round(wall, 3),
            "setup_time_s": round(setup_s, 3),
            "real_time_factor": round(sim_t / wall, 3) if wall > 0 else None,
            "physics_steps": state["step"],
            "timestep_s": dt,
            "control_rate_hz": sc.control_rate_hz,
            "log_rate_hz": float(log_rate_hz),
            "collisions": tracker.collisions,
            "contact_steps": tracker.contact_steps,
            "collision_pairs": tracker.collision_pairs,
            "collision_events": tracker.n_events,
            "first_events": _describe_events(log, sc, limit=20),
            **km.summary(),
            "safety_violations_evaluated": f"pair-samples with ||p_ij|| < r_s = {sc.gains.r_s} m at the "
                                           f"control rate ({sc.control_rate_hz:g} Hz)",
            "interrupted": state["interrupted"],
            "finished": state["step"] >= n_steps,
        }
        if state["error"]:
            summary["error"] = state["error"]
        return summary, log

    def flush(final: bool = False) -> tuple[dict, dict]:
        summary, log = snapshot()
        if out is not None:
            write_outputs(out, summary, log, compress=final)
        return summary, log

    def record(t: float, c) -> None:
        r = state["rows"]
        if r >= T:
            return
        L["t"][r] = t
        L["pos"][r] = dyn.positions()
        L["vel"][r] = dyn.velocities()
        L["quat"][r] = dyn.quaternions()
        L["u"][r] = c.u
        L["u_formation"][r] = c.formation
        L["u_collision"][r] = c.collision
        L["u_obstacle"][r] = c.obstacle
        L["u_guard"][r] = c.guard    # the guard part of u_obstacle (mjswarm addition)
        L["thrust"][r] = dyn.rotor_thrusts
        L["targets"][r] = c.targets
        if K:
            L["obstacle_pos"][r] = world.obstacle_positions(t)
        L["barrier_origin"][r] = ctrl.formation.origin(t)
        state["rows"] = r + 1

    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        tqdm = None
    bar = None
    if progress and tqdm is not None:
        bar = tqdm(total=round(sc.duration, 3), unit="sim s", desc=f"{sc.name} {dynamics} s{sc.seed}",
                   bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}{postfix}]")

    next_flush = flush_every_s
    c = None
    has_obs = K > 0
    try:
        for s in range(n_steps):
            t = s * dt
            if s % k_ctrl == 0:
                p = dyn.positions()
                v = dyn.velocities()
                if has_obs:
                    op = world.obstacle_positions(t)
                    ov = world.obstacle_velocities(t)
                else:
                    op = ov = np.zeros((0, 3))
                c = ctrl.compute(t, p, v, op, ov)
                dyn.set_command(c.u)
                tracker.observe_altitude(p[:, 2])
                km.observe_control(t, p, c.targets)
                if step_callback is not None:
                    step_callback(t, dyn, c)
                if bar is not None and s % (k_ctrl * 10) == 0 and s:
                    bar.update(round(k_ctrl * 10 * dt, 9))
                    if tracker.n_events:
                        bar.set_postfix_str(f"events {tracker.n_events}", refresh=False)
                if t >= next_flush - 1e-9 and out is not None:
                    flush()
                    next_flush += flush_every_s
            if s % log_every == 0:
                record(t, c)
            dyn.step(1)        # attitude loop (full) / m u (point), mocap obstacles at t, mj_step
            state["step"] = s + 1
            tracker.update(t, data)
            km.observe_step(t, dyn.positions(), world.obstacle_positions(t) if has_obs else _EMPTY)
        t_end = n_steps * dt
        if n_steps % log_every == 0 and c is not None:
            record(t_end, c)
    except KeyboardInterrupt:
        state["interrupted"] = True
        if bar is not None:
            bar.close()
        flush(final=False)
        raise
    except Exception as exc:
        state["error"] = f"{type(exc).__name__}: {exc}"
        if bar is not None:
            bar.close()
        flush(final=False)
        raise
    if bar is not None:
        bar.update(max(round(sc.duration - bar.n, 9), 0.0))
        bar.close()
    summary, log = flush(final=True)
    if video and out is not None:
        from .render import render_run  # written by the render engineer; heavy import, lazy

        kw = {"cameras": cameras} if cameras else {}
        render_run(out, video, **kw)
        summary["video"] = str(video)
        _atomic_write(out / "summary.json", lambda f: json.dump(summary, f, indent=2), mode="w")
    return RunResult(summary=summary, log=log, out_dir=out)


_EMPTY = np.zeros((0, 3))


def _describe_events(log: dict, sc: Scenario, limit: int = 20) -> list:
    """The first ``limit`` collision events as readable dicts (t, kind, drone, other)."""
    from .metrics import KIND_KEYS

    out = []
    for t, k, a, b in list(zip(log["event_t"], log["event_kind"], log["event_a"], log["event_b"]))[:limit]:
        k, a, b = int(k), int(a), int(b)
        if k == 3:
            other = f"drone{b}"
        elif k == 2:
            other = sc.obstacles[b].name or f"obstacle{b}"
        elif k == 1:
            other = sc.buildings[b].name or f"building{b}"
        else:
            other = "ground"
        out.append({"t": round(float(t), 4), "kind": KIND_KEYS.get(k, str(k)), "drone": a, "other": other})
    return out


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:.3f}"
    return str(v)


def format_summary(s: dict) -> str:
    """A short human-readable table of a summary dict."""
    lines = [
        f"{s['scenario']}  dynamics={s['dynamics']}  seed={s['seed']}  drones={s['drones']}"
        + (f"  disabled={','.join(s['disable'])}" if s.get("disable") else "")
        + ("  INTERRUPTED" if s.get("interrupted") else ""),
        f"simulated {s['sim_time_s']:.1f} s in {s['wall_time_s']:.1f} s wall "
        f"(real-time factor {_fmt(s.get('real_time_factor'))})",
        "",
        f"{'':22}" + "".join(f"{k:>16}" for k in KIND_ORDER),
        f"{'collisions (events)':22}" + "".join(f"{s['collisions'][k]:>16}" for k in KIND_ORDER),
        f"{'contact steps':22}" + "".join(f"{s['contact_steps'][k]:>16}" for k in KIND_ORDER),
        f"{'pairs in contact':22}" + "".join(f"{s.get('collision_pairs', {}).get(k, '-'):>16}" for k in KIND_ORDER),
        "",
    ]
    rows = [
        ("min pair distance (m)", s.get("min_pair_distance_m")),
        ("  after deployment (m)", s.get("min_pair_distance_after_deployment_m")),
        ("min obstacle clearance (m)", s.get("min_obstacle_clearance_m")),
        ("min building clearance (m)", s.get("min_building_clearance_m")),
        ("safety violations", s.get("safety_violations")),
        ("formation RMS error (m)", s.get("formation_rms_error_m")),
        ("max altitude deviation (m)", s.get("max_altitude_deviation_m")),
        ("completed", f"{s.get('completed')} ({s.get('drones_completed')}/{s['drones']} passed "
                      f"x = {_fmt(s.get('completion_x_m'))})"),
    ]
    lines += [f"{k:28}{_fmt(v)}" for k, v in rows]
    ev = s.get("first_events") or []
    if ev:
        lines.append("first collision events: " + "; ".join(
            f"t={e['t']:.2f} s drone{e['drone']}-{e['other']}" for e in ev[:5])
            + (f" (+{s.get('collision_events') - 5} more)" if s.get("collision_events", 0) > 5 else ""))
    return "\n".join(lines)


def cli_run(args) -> int:
    """``mjswarm run SCENARIO [--dynamics] [--seed] [--duration] [--set K=V] [--out] [--disable] [--video]``."""
    sc = load_scenario(args.scenario)
    overrides = list(getattr(args, "overrides", None) or [])
    if getattr(args, "seed", None) is not None:
        overrides.append(f"seed={int(args.seed)}")
    if getattr(args, "duration", None) is not None:
        overrides.append(f"duration={float(args.duration)!r}")
    sc = apply_overrides(sc, overrides)
    out = Path(args.out) if args.out else default_out_dir(sc, args.dynamics)
    # SIGTERM (e.g. `timeout`, a job scheduler) saves the log like Ctrl-C does.
    import signal
    import threading

    def _term(signum, frame):
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, _term) if threading.current_thread() is threading.main_thread() else None
    try:
        res = run(sc, dynamics=args.dynamics, out_dir=out, disable=args.disable,
                  progress=not getattr(args, "quiet", False), video=getattr(args, "video", None),
                  cameras=getattr(args, "camera", None))
    finally:
        if old is not None:
            signal.signal(signal.SIGTERM, old)
    print(format_summary(res.summary))
    print(f"\nwrote {out / 'summary.json'} and {out / 'log.npz'}"
          + (f" and {args.video}" if getattr(args, "video", None) else ""))
    return 0
