"""Deterministic dynamic programming over the gear: the cheapest gear sequence for given stage costs.

The state is the gear and the time spent in it (in intervals, counted up to the minimum dwell
``dwell``): a shift is allowed only after ``dwell`` intervals in a gear, and costs
``shift_penalty``. Before the first interval the car is in ``initial_gear`` with no dwell
restriction (as the shift controller starts). Each step is one min-plus product over all
states at once (numpy); the sequence is read back from the argmins.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GearSequence:
    """``gears[k]`` (1-based) in interval ``k``; ``cost`` is the total the DP minimised (stage costs + penalties)."""

    gears: np.ndarray
    cost: float

    @property
    def shifts(self) -> int:
        return int(np.count_nonzero(np.diff(self.gears)))


def transition_rule(gears: int, dwell: int, shift_penalty: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gear of each state (index i*dwell + d: gear i, d+1 intervals in it), and per pair of states
    the penalty (inf where not allowed), (S, S) with S = gears * dwell."""
    gear = np.repeat(np.arange(gears), dwell)
    count = np.tile(np.arange(dwell), gears)
    same = gear[:, None] == gear[None, :]
    stay = same & (count[None, :] == np.minimum(count[:, None] + 1, dwell - 1))
    shift = ~same & (count[:, None] == dwell - 1) & (count[None, :] == 0)
    penalty = np.where(stay, 0.0, np.where(shift, shift_penalty, np.inf))
    return gear, count, penalty


def optimal_gears(cost: np.ndarray, shift_penalty: float = 0.0, dwell: int = 1, initial_gear: int = 1) -> GearSequence:
    """The sequence minimising sum_k cost[k, g_(k-1), g_k] + ``shift_penalty`` x shifts.

    ``cost`` is (N, n, n): interval, previous gear, gear (0-based); ``dwell`` (>= 1 intervals)
    the minimum time in a gear between shifts.
    """
    steps, gears = cost.shape[0], cost.shape[1]
    if dwell < 1 or shift_penalty < 0 or not 1 <= initial_gear <= gears:
        raise ValueError(f"need dwell >= 1, shift penalty >= 0 and initial gear in 1..{gears}")
    gear, _, penalty = transition_rule(gears, dwell, shift_penalty)
    value = np.full(gear.size, np.inf)
    value[(initial_gear - 1) * dwell + dwell - 1] = 0.0
    back = np.empty((steps, gear.size), dtype=np.intp)
    pick = np.arange(gear.size)
    for k in range(steps):
        total = value[:, None] + (cost[k][gear[:, None], gear[None, :]] + penalty)
        back[k] = np.argmin(total, axis=0)
        value = total[back[k], pick]
    state = int(np.argmin(value))
    if not np.isfinite(value[state]):
        raise ValueError("no gear sequence is possible (every one exceeds the rev limit somewhere)")
    best = float(value[state])
    states = np.empty(steps, dtype=np.intp)
    for k in range(steps - 1, -1, -1):
        states[k] = state
        state = back[k, state]
    return GearSequence(gear[states] + 1, best)


def sequence_cost(cost: np.ndarray, gears: np.ndarray, initial_gear: int = 1) -> float:
    """sum_k cost[k, g_(k-1), g_k] along ``gears`` (1-based), g_(-1) = ``initial_gear``."""
    g = np.asarray(gears, int) - 1
    previous = np.concatenate([[initial_gear - 1], g[:-1]])
    return float(cost[np.arange(len(g)), previous, g].sum())
