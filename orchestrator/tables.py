"""Lookup tables as the FMUs evaluate them: linear, holding or extrapolating at the edges.

The FMUs hold tables of fixed size. A smaller table is padded by extending its grid
with the last spacing and filling the new points with the table's own values there
(held or linearly extrapolated), so the padded table gives exactly the same numbers
everywhere as the original.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.interpolate import RegularGridInterpolator


def interpolate(grids: Sequence[np.ndarray], values: np.ndarray, points, extrapolate: bool):
    """Evaluate an n-D linear table at ``points`` (shape ``(..., n)``)."""
    points = np.asarray(points, dtype=float)
    if not extrapolate:
        lows = np.array([g[0] for g in grids])
        highs = np.array([g[-1] for g in grids])
        points = np.clip(points, lows, highs)
    table = RegularGridInterpolator(tuple(grids), values, bounds_error=False, fill_value=None)
    return table(points)


def pad_table(grids: Sequence[np.ndarray], values: np.ndarray, sizes: Sequence[int],
              extrapolate: bool) -> tuple[list[np.ndarray], np.ndarray]:
    """Pad a table to ``sizes`` points per axis without changing what it evaluates to."""
    padded_grids = []
    for grid, size in zip(grids, sizes):
        extra = size - len(grid)
        step = grid[-1] - grid[-2]
        padded_grids.append(np.concatenate([grid, grid[-1] + step * np.arange(1, extra + 1)]))
    mesh = np.stack(np.meshgrid(*padded_grids, indexing="ij"), axis=-1)
    padded_values = interpolate(grids, values, mesh, extrapolate)
    # keep the original numbers bit for bit where they were given
    padded_values[tuple(slice(0, len(g)) for g in grids)] = values
    return padded_grids, padded_values
