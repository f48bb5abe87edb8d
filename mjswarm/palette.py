"""One colour per drone, shared by the MJCF builder, the videos and the plots."""
from __future__ import annotations

#: RGB in [0, 1]; drone i (0-based) uses PALETTE[i % len(PALETTE)].
PALETTE: tuple[tuple[float, float, float], ...] = tuple(
    tuple(int(h[k:k + 2], 16) / 255.0 for k in (1, 3, 5))
    for h in (
        "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b",
        "#e377c2", "#17becf", "#bcbd22", "#393b79", "#e7298a", "#66a61e",
        "#7f7f7f", "#a6761d", "#1b9e77", "#fdbf6f",
    )
)


def drone_color(i: int) -> tuple[float, float, float]:
    """RGB of drone ``i`` (0-based), the same in the world file, videos and plots."""
    return PALETTE[int(i) % len(PALETTE)]
