"""Buildings as sensed walls (mjswarm; the authors' code clamps y to [6.5, 13.5] instead).

Each UAV senses, within its detection range r_d, the closest point of every building box
and treats it as an obstacle point of radius r_ok = 0 in the paper's obstacle laws
(Eq. 11-19 planar, Eq. 20-26 3D: the same range + field-of-view test, the same
translational and rotational potentials, with ``r_a = r_d + 0``), and as a surface for the
omnidirectional guard (:func:`mjswarm.control.obstacle.guard`). Nothing is clamped: a UAV
is kept off a wall only by the accelerations it commands, like off any obstacle.
"""
from __future__ import annotations

import numpy as np

from ..geometry import box_distance  # noqa: F401 (signed distance, re-exported for the laws)

from ..model.specs import BuildingSpec


def building_arrays(buildings: tuple[BuildingSpec, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(B, 3) lower and upper corners."""
    if not buildings:
        return np.zeros((0, 3)), np.zeros((0, 3))
    return (np.array([b.lo for b in buildings], float), np.array([b.hi for b in buildings], float))


def box_surface(p: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closest surface point of each box to each point, vectorised.

    Returns ``(q (N,B,3) closest surface point, n (N,B,3) unit outward normal at p,
    d (N,B) signed distance, negative inside)``. Outside: q is the Euclidean closest
    point and n = (p - q)/d. Inside: q is the point on the nearest face and n its outward
    face normal.
    """
    p = np.asarray(p, float)[:, None, :]
    lo, hi = lo[None], hi[None]
    q = np.clip(p, lo, hi)
    diff = p - q
    d_out = np.linalg.norm(diff, axis=-1)
    inside = d_out <= 1e-12
    # inside: distance to each face, pick the nearest
    to_lo, to_hi = p - lo, hi - p                       # (N,B,3) each >= 0 inside
    faces = np.concatenate([to_lo, to_hi], axis=-1)     # (N,B,6)
    k = np.argmin(faces, axis=-1)
    depth = np.take_along_axis(faces, k[..., None], axis=-1)[..., 0]
    axis = k % 3
    sign = np.where(k < 3, -1.0, 1.0)
    n_in = np.zeros_like(diff)
    np.put_along_axis(n_in, axis[..., None], sign[..., None], axis=-1)
    q_in = p + n_in * depth[..., None]                  # the point on the nearest face
    n_out = diff / np.maximum(d_out, 1e-12)[..., None]
    n = np.where(inside[..., None], n_in, n_out)
    qq = np.where(inside[..., None], q_in, np.broadcast_to(q, diff.shape))
    d = np.where(inside, -depth, d_out)
    return qq, n, d


