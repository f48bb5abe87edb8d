"""Obstacle detection and avoidance: the paper's Eq. 11-19 (planar) and Eq. 20-26 / Alg. 3 (3D),
plus the mjswarm omnidirectional guard. Everything is vectorised over (N UAVs, K obstacles).

Geometry (shared with walls): for every UAV i and obstacle k the controller needs the
"obstacle point" the paper's laws use. mjswarm writes each law with
``rel_ik = p_i - q_ik`` where q_ik is the sphere's centre, the closest point of a
cylinder's axis segment (so ``||rel||`` is the horizontal distance to the axis beside a
cylinder), or the closest point of a building box (``r_ok = 0``, :mod:`.walls`). Then
``||rel|| = d_surface + r_ok`` and ``rel/||rel||`` is the outward surface normal.

Detection (Eq. 11 / 20): ``||rel|| <= r_d + r_ok`` and the field-of-view test
(``gains.fov_rule``):

- planar 'bearing' (default): ``|wrap(atan2(o_y - p_y, o_x - p_x) - psi_i)| < theta_FOV``
  with psi_i the heading; 'code': Eq. 12's atan (quadrant-blind) without the 'or';
  'paper': Eq. 12 as printed, atan and ``or |atan((o_z-p_z)/(o_x-p_x))| <= theta_FOV``
  (true for every obstacle at the UAV's altitude);
- 3D (Eq. 21): ``acos((o_k - p_i).h_i / ||o_k - p_i||) <= theta_FOV``.

The heading h_i is v_i/||v_i||, or the barrier's direction of motion when
``||v_i|| < gains.heading_min_speed`` (Eq. 21 divides by ||v_i|| = 0 at take-off).

Avoidance for a detected obstacle (Eq. 14, 16/26, 18, 19):

    grad U_p = (||k_v rel|| - r_a) rel/||rel||,   r_a = r_d + r_ok       (Eq. 13-14)
    grad U_r = k_r T_r(alpha) rel                                      (Eq. 16 / 26)
    alpha = pi/2 (r_d - s)/(r_d - r_s) for r_s < s < r_d               (Eq. 18)
    u_o = -k_o1 sum grad U_p - sum grad U_r - k_o2 v_i                 (Eq. 19)

T_r = Rz(alpha) in the xy plane (planar, Eq. 17; rel's z is dropped) or
T_rx T_ry T_rz = Ry(alpha) Rz(alpha) (3D, Eq. 23-25, T_rx = I). The UAVs hold yaw 0, so
their body axes are the world axes and the rotations are applied in the world frame.
``gains.alpha_rule='surface'`` measures s as the surface distance and keeps
alpha = pi/2 inside r_s; 'literal' uses the centre distance and alpha = 0 outside
(r_s, r_d) (the code). ``gains.obstacle_sum='detected'`` sums Eq. 19 over the detected
obstacles; 'all' over all of them once one is detected (text and code). The k_o2
damping acts only while something is detected.

Guard (mjswarm, see docs/paper-choices.md): with the approach speed
``w = max(0, -(v_i - v_k).n_ik)``, the predicted cage clearance
``g = d_surface - R - guard_lookahead * w`` (R the cage radius) and
``phi = max(0, 1 - g/r_s)``,

    u_g = sum_k phi_ik (guard_gain + guard_damping * w) n_ik

for every obstacle and building regardless of the field of view: zero while the cage is
more than r_s (plus the lookahead distance) from the surface, growing linearly to
guard_gain at contact, plus damping of the approach speed.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.specs import ObstacleSpec
from .params import SwarmGains


@dataclass(frozen=True)
class ObstacleGeometry:
    """Shapes of the K obstacles (positions are passed at each call)."""

    radii: np.ndarray        # (K,)
    is_cylinder: np.ndarray  # (K,) bool
    heights: np.ndarray      # (K,)

    @classmethod
    def from_specs(cls, specs: tuple[ObstacleSpec, ...]) -> "ObstacleGeometry":
        return cls(np.array([o.radius for o in specs], float),
                   np.array([o.shape == "cylinder" for o in specs], bool),
                   np.array([o.height for o in specs], float))

    def __len__(self) -> int:
        return len(self.radii)


def obstacle_surface(p: np.ndarray, centers: np.ndarray, geom: ObstacleGeometry
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Paper-law obstacle points and surface geometry, vectorised over (N, K).

    Returns ``(q (N,K,3), n (N,K,3) outward unit normal at p, d (N,K) signed surface distance)``
    with ``p - q = n (d + r)``: q is the sphere centre, or for a cylinder the point of its
    axis segment closest to p (the closest point of the finite cylinder when p is beyond a cap).
    """
    p = np.asarray(p, float)[:, None, :]
    c = np.asarray(centers, float)[None, :, :]
    r = geom.radii[None, :]
    # spheres
    rel_s = p - c
    dc_s = np.linalg.norm(rel_s, axis=-1)
    n_s = np.where(dc_s[..., None] > 1e-12, rel_s / np.maximum(dc_s, 1e-12)[..., None], np.array([-1.0, 0, 0]))
    d_s = dc_s - r
    # finite vertical cylinders
    half = 0.5 * geom.heights[None, :]
    rxy = rel_s.copy()
    rxy[..., 2] = 0.0
    rho = np.linalg.norm(rxy, axis=-1)
    e_r = np.where(rho[..., None] > 1e-12, rxy / np.maximum(rho, 1e-12)[..., None], np.array([-1.0, 0, 0]))
    radial = rho - r
    dz = rel_s[..., 2]
    vert = np.abs(dz) - half
    e_z = np.zeros_like(rel_s)
    e_z[..., 2] = np.where(dz >= 0, 1.0, -1.0)
    side = vert <= 0
    cap = (radial <= 0) & (vert > 0)
    corner = (radial > 0) & (vert > 0)
    d_c = np.where(side, radial, np.where(cap, vert, np.hypot(np.maximum(radial, 0), np.maximum(vert, 0))))
    inside = (radial <= 0) & side
    d_c = np.where(inside, np.maximum(radial, vert), d_c)
    n_corner = e_r * np.maximum(radial, 0)[..., None] + e_z * np.maximum(vert, 0)[..., None]
    n_corner = n_corner / np.maximum(np.linalg.norm(n_corner, axis=-1), 1e-12)[..., None]
    use_z = cap | (inside & (vert > radial))
    n_c = np.where(use_z[..., None], e_z, np.where(corner[..., None], n_corner, e_r))
    cyl = geom.is_cylinder[None, :, None]
    n = np.where(cyl, n_c, n_s)
    d = np.where(geom.is_cylinder[None, :], d_c, d_s)
    q = p - n * (d + r)[..., None]
    return q, n, d


def headings(v: np.ndarray, fallback: np.ndarray, min_speed: float) -> np.ndarray:
    """(N, 3) unit flight directions: v_i/||v_i||, or ``fallback`` when ||v_i|| < min_speed."""
    s = np.linalg.norm(v, axis=1, keepdims=True)
    f = np.asarray(fallback, float)
    nf = np.linalg.norm(f)
    f = f / nf if nf > 0 else np.array([1.0, 0.0, 0.0])
    return np.where(s >= min_speed, v / np.maximum(s, 1e-12), f[None, :])


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def in_fov(rel: np.ndarray, h: np.ndarray, gains: SwarmGains, mode: str) -> np.ndarray:
    """Field-of-view test (Eq. 12 planar, Eq. 21 3D) of the obstacle points ``p - rel``, (N, K)."""
    th = np.radians(gains.fov_deg)
    to = -rel                                  # o_k - p_i
    hb = h[:, None, :]
    if mode == "3d":
        nrm = np.linalg.norm(to, axis=-1)
        cosang = np.sum(to * hb, axis=-1) / np.maximum(nrm, 1e-12)
        return np.arccos(np.clip(cosang, -1.0, 1.0)) <= th
    if gains.fov_rule == "bearing":
        b = np.arctan2(to[..., 1], to[..., 0])
        psi = np.arctan2(hb[..., 1], hb[..., 0])
        return np.abs(_wrap(b - psi)) < th
    with np.errstate(divide="ignore", invalid="ignore"):
        lhs = np.abs(np.arctan(to[..., 1] / to[..., 0]) - np.arctan(hb[..., 1] / hb[..., 0])) < th
        if gains.fov_rule == "paper":
            lhs = lhs | (np.abs(np.arctan(to[..., 2] / to[..., 0])) <= th)
    return lhs


def rotation_alpha(dist_centre: np.ndarray, r_ok: np.ndarray, gains: SwarmGains) -> np.ndarray:
    """Eq. 18, (N, K). 'surface': s = ||rel|| - r_ok, alpha = pi/2 for s <= r_s; 'literal': s = ||rel||."""
    rd, rs = gains.r_d, gains.r_s
    if gains.alpha_rule == "literal":
        s = dist_centre
        return np.where((s >= rs) & (s < rd), 0.5 * np.pi * (rd - s) / (rd - rs), 0.0)
    s = dist_centre - r_ok
    return np.where(s < rd, 0.5 * np.pi * np.clip((rd - s) / (rd - rs), 0.0, 1.0), 0.0)


def rotate(rel: np.ndarray, alpha: np.ndarray, mode: str) -> np.ndarray:
    """T_r rel: Rz(alpha) (Eq. 17) or Ry(alpha) Rz(alpha) (Eq. 23-25, T_rx = I)."""
    c, s = np.cos(alpha), np.sin(alpha)
    x, y, z = rel[..., 0], rel[..., 1], rel[..., 2]
    X, Y = c * x - s * y, s * x + c * y
    if mode != "3d":
        return np.stack([X, Y, z], axis=-1)
    return np.stack([c * X + s * z, Y, -s * X + c * z], axis=-1)


def avoidance(p: np.ndarray, v: np.ndarray, rel: np.ndarray, r_ok: np.ndarray, always: np.ndarray,
              h: np.ndarray, gains: SwarmGains, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 11-19 (planar) / Eq. 20-26 (3D) for all UAVs and obstacle points at once.

    ``rel`` (N,K,3) = p_i - q_ik; ``r_ok`` (K,) obstacle radii (0 for walls); ``always`` (K,)
    marks real obstacles (summed under obstacle_sum='all'; sensed walls count only in range).
    Returns ``(u_o (N,3), detected (N,K) bool)``.
    """
    n_uav = len(p)
    if rel.shape[1] == 0:
        return np.zeros((n_uav, 3)), np.zeros((n_uav, 0), bool)
    rel = np.array(rel, float)
    if mode != "3d":
        rel[..., 2] = 0.0
    dist = np.linalg.norm(rel, axis=-1)
    valid = dist > 1e-9
    in_range = valid & (dist <= gains.r_d + r_ok[None, :])           # Eq. 11 / 20
    det = in_range & in_fov(rel, h, gains, mode)                      # Eq. 12 / 21
    any_det = det.any(axis=1)
    if gains.obstacle_sum == "all":
        use = valid & (always[None, :] | in_range) & any_det[:, None]
    else:
        use = det
    kv = np.asarray(gains.k_v)
    unit = rel / np.maximum(dist, 1e-12)[..., None]
    ra = gains.r_d + r_ok[None, :]
    gp = (np.linalg.norm(kv * rel, axis=-1) - ra)[..., None] * unit   # Eq. 14
    alpha = rotation_alpha(dist, r_ok[None, :], gains)                # Eq. 18
    gr = gains.k_r * rotate(rel, alpha, mode)                         # Eq. 16 / 26
    w = use[..., None]
    u = -gains.k_o1 * np.sum(gp * w, axis=1) - np.sum(gr * w, axis=1)
    u = u - gains.k_o2 * v * any_det[:, None]                         # Eq. 19
    return u, det


def guard(v: np.ndarray, n: np.ndarray, d_surface: np.ndarray, v_obs: np.ndarray, cage_radius: float,
          gains: SwarmGains) -> np.ndarray:
    """mjswarm omnidirectional guard, (N, 3): a radial push wherever the cage is within r_s of a
    surface (see the module docstring). ``n``/``d_surface`` (N,K,...) from obstacle_surface or
    walls.box_surface, ``v_obs`` (K,3) the surfaces' velocities."""
    if n.shape[1] == 0:
        return np.zeros((len(v), 3))
    approach = np.maximum(0.0, -np.sum((v[:, None, :] - v_obs[None, :, :]) * n, axis=-1))
    g = d_surface - cage_radius - gains.guard_lookahead * approach
    phi = np.clip(1.0 - g / gains.r_s, 0.0, None)
    mag = phi * (gains.guard_gain + gains.guard_damping * approach)
    return np.sum(mag[..., None] * n, axis=1)
