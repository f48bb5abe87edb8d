"""Signed distances from points to the world's shapes, vectorised (negative = inside).

One implementation serves the run metrics (:mod:`mjswarm.metrics`), the controller's
wall sensing (:mod:`mjswarm.control.walls`), the numpy reference and the comparison
(:mod:`mjswarm.compare`). Points ``p`` have shape ``(..., N, 3)``; shape centres may carry
the same leading dimensions (``(..., K, 3)``, e.g. moving obstacles over time) or none.
Results have shape ``(..., N, K)``.
"""
from __future__ import annotations

import numpy as np


def _rel(p: np.ndarray, center: np.ndarray) -> np.ndarray:
    return np.asarray(p, float)[..., :, None, :] - np.asarray(center, float)[..., None, :, :]


def _norm(x: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis (einsum: faster than np.linalg.norm on small arrays,
    which matters in the per-physics-step metrics)."""
    return np.sqrt(np.einsum("...k,...k->...", x, x))


def sphere_distance(p: np.ndarray, center: np.ndarray, radius: np.ndarray) -> np.ndarray:
    """Signed distance to the surfaces of K spheres."""
    return _norm(_rel(p, center)) - np.asarray(radius, float)


def cylinder_distance(p: np.ndarray, center: np.ndarray, radius: np.ndarray, height: np.ndarray) -> np.ndarray:
    """Signed distance to K finite vertical (z-axis) cylinders of ``height``, centred at ``center``."""
    d = _rel(p, center)
    dr = np.hypot(d[..., 0], d[..., 1]) - np.asarray(radius, float)
    dz = np.abs(d[..., 2]) - np.asarray(height, float) / 2
    outside = np.hypot(np.maximum(dr, 0.0), np.maximum(dz, 0.0))
    inside = np.minimum(np.maximum(dr, dz), 0.0)
    return outside + inside


def box_distance(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Signed distance to B axis-aligned boxes [lo, hi] ((B, 3) each)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    q = np.abs(_rel(p, (lo + hi) / 2)) - (hi - lo) / 2
    outside = _norm(np.maximum(q, 0.0))
    inside = np.minimum(q.max(axis=-1), 0.0)
    return outside + inside


def obstacle_distance(p: np.ndarray, obs_pos: np.ndarray, is_cylinder: np.ndarray, radius: np.ndarray,
                      height: np.ndarray) -> np.ndarray:
    """Signed distance to K obstacles, each a sphere or a vertical cylinder."""
    p = np.asarray(p, float)
    obs_pos = np.asarray(obs_pos, float)
    K = obs_pos.shape[-2]
    out_shape = np.broadcast_shapes(p.shape[:-2], obs_pos.shape[:-2]) + (p.shape[-2], K)
    if K == 0:
        return np.zeros(out_shape)
    cyl = np.asarray(is_cylinder, bool)
    out = np.empty(out_shape)
    if (~cyl).any():
        out[..., ~cyl] = sphere_distance(p, obs_pos[..., ~cyl, :], np.asarray(radius)[~cyl])
    if cyl.any():
        out[..., cyl] = cylinder_distance(p, obs_pos[..., cyl, :], np.asarray(radius)[cyl],
                                          np.asarray(height)[cyl])
    return out
