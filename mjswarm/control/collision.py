"""Inter-vehicle collision avoidance: the paper's Eq. 9-10 and Alg. 2 over the Eq. 4 neighbours.

For a pair (i, j) with ``p_ij = p_j - p_i`` and ``v_ij = v_j - v_i``:

    u_cij = -k_c1 p_c + k_c2 v_ij,   p_c = 1/(||p_ij|| - r_s)^2 * p_ij/||p_ij||   (Eq. 9-10)

and ``u_ci = sum_j u_cij`` over the pairs selected by ``gains.collision_neighbours``:
``'detection'`` -- the Eq. 4 neighbour set ``||p_ij|| < r_d`` (default); ``'safety'`` --
Alg. 2's test ``||p_ij|| < r_s`` (leaves too little room to brake, see
docs/paper-choices.md); ``'all'`` -- every other UAV (the authors' code). A UAV whose
centre is below ``gains.collision_min_altitude`` ignores the law (it is on or just above
the ground; the code applies it only near the flight altitude). Pairs come from a
scipy cKDTree (``query_pairs``), never an N x N Python loop.

With ``gains.collision_lookahead > 0`` (mjswarm) Eq. 10 is evaluated at the predicted
distance ``d - lookahead * closing speed``, so fast-closing pairs react earlier; the
neighbour set is then taken with r_d + lookahead * (largest closing speed bound) -- in
practice r_d + lookahead * 2 * v_cap, see :func:`collision_avoidance`.

Eq. 10 is singular at ``||p_ij|| = r_s`` (and Alg. 2 applies it only inside r_s, where
1/(d - r_s)^2 is finite again but huge): mjswarm bounds the spring term of each pair to
``gains.collision_u_max``, i.e. ``|k_c1 p_c| = min(k_c1/(d - r_s)^2, collision_u_max)``,
with the bound itself at ``d = r_s``. Coincident UAVs (d = 0) are pushed apart along +x/-x
(lower index to -x) so the law stays finite and deterministic.
"""
from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .params import SwarmGains


def neighbour_pairs(p: np.ndarray, radius: float | None) -> np.ndarray:
    """(M, 2) index pairs i < j with ``||p_i - p_j|| < radius`` (Eq. 4 with r = radius); all pairs
    when ``radius`` is None."""
    n = len(p)
    if n < 2:
        return np.zeros((0, 2), dtype=np.intp)
    if radius is None:
        i, j = np.triu_indices(n, 1)
        return np.stack([i, j], axis=1).astype(np.intp)
    pairs = cKDTree(p).query_pairs(r=radius, output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros((0, 2), dtype=np.intp)
    d = np.linalg.norm(p[pairs[:, 1]] - p[pairs[:, 0]], axis=1)
    pairs = pairs[d < radius]          # Eq. 4 is strict; query_pairs is <=
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def pair_spring(d: np.ndarray, gains: SwarmGains) -> np.ndarray:
    """Magnitude of ``k_c1 p_c`` (Eq. 10) for centre distances ``d``, bounded by collision_u_max.

    With ``gains.collision_fade`` (mjswarm, default) the bounded term is faded in linearly
    over the detection shell, ``x clip((r_d - d)/(r_d - r_s), 0, 1)``, so it is continuous
    at d = r_d instead of jumping from 0 to the bound (k_c1/(d - r_s)^2 >= k_c1 there)."""
    d = np.asarray(d, float)
    gap2 = (d - gains.r_s) ** 2
    with np.errstate(divide="ignore"):
        mag = np.where(gap2 > 0, gains.k_c1 / np.where(gap2 > 0, gap2, 1.0), np.inf)
    mag = np.minimum(mag, gains.collision_u_max)
    if gains.collision_fade:
        mag = mag * np.clip((gains.r_d - d) / (gains.r_d - gains.r_s), 0.0, 1.0)
    return mag


def collision_avoidance(p: np.ndarray, v: np.ndarray, gains: SwarmGains) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 9-10 / Alg. 2 for all UAVs: returns ``(u_c (N, 3), pairs (M, 2))``."""
    rule = gains.collision_neighbours
    radius = {"safety": gains.r_s, "detection": gains.r_d, "all": None}[rule]
    if radius is not None and gains.collision_lookahead > 0:
        # pairs the predicted distance can bring inside the radius: closing speed <= 2 max speed
        radius = radius + gains.collision_lookahead * 2.0 * float(np.max(np.linalg.norm(v, axis=1), initial=0.0))
    pairs = neighbour_pairs(p, radius)
    u = np.zeros_like(p, dtype=float)
    if len(pairs) == 0:
        return u, pairs
    i, j = pairs[:, 0], pairs[:, 1]
    pij = p[j] - p[i]
    d = np.linalg.norm(pij, axis=1)
    e = np.where(d[:, None] > 1e-9, pij / np.maximum(d, 1e-9)[:, None], np.array([1.0, 0.0, 0.0]))
    vij = v[j] - v[i]
    closing = np.maximum(0.0, -np.sum(vij * e, axis=1))
    spring = pair_spring(d - gains.collision_lookahead * closing, gains)[:, None] * e   # k_c1 p_c, bounded
    uij = -spring + gains.k_c2 * vij                     # Eq. 9 for i (j gets the negative)
    np.add.at(u, i, uij)
    np.add.at(u, j, -uij)
    u[p[:, 2] < gains.collision_min_altitude] = 0.0
    return u, pairs
