"""The figures of a study: each metric against each swept key, per schedule and cycle; the Pareto front.

From the ok rows of ``runs.parquet``. One PNG per swept key (``metrics_vs_<key>.png``), a panel
per metric, a line per schedule and cycle (and per value of the other swept keys). With the WOT
column, ``pareto.png``: fuel economy against 0-97 km/h time of every run, the runs that no other
run beats on both (higher km/l and shorter time) joined as the front.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from orchestrator.atomic import atomic_write
from orchestrator.metrics import LABELS
from orchestrator.sweep.table import METRIC_COLUMNS, WOT_COLUMN, swept_keys

AXIS_LABELS = {**LABELS, WOT_COLUMN: "0-97 km/h (s)"}


def plot_sweep(table: str | Path, folder: str | Path) -> list[Path]:
    """Write the study's figures for the table ``table`` into ``folder``; return their paths."""
    frame = pd.read_parquet(table)
    frame = frame[frame["status"] == "ok"]
    folder = Path(folder)
    metrics = [m for m in (*METRIC_COLUMNS, WOT_COLUMN) if m in frame and frame[m].notna().any()]
    if frame.empty:
        return []
    written = [_against(frame, key, metrics, folder / f"metrics_vs_{key}.png") for key in swept_keys(frame)]
    if WOT_COLUMN in metrics:
        written.append(_pareto(frame, folder / "pareto.png"))
    return written


def pareto_front(time_s: np.ndarray, economy: np.ndarray) -> np.ndarray:
    """Indices of the runs no other run beats on both (shorter or equal time and higher or equal km/l,
    one of them strictly), by rising time."""
    order = np.lexsort((-economy, time_s))
    front, best = [], -math.inf
    for index in order:
        if economy[index] > best:
            front.append(index)
            best = economy[index]
    return np.array(front, dtype=int)


def _against(frame: pd.DataFrame, key: str, metrics: list[str], path: Path) -> Path:
    from matplotlib.figure import Figure

    columns = 3
    rows = math.ceil(len(metrics) / columns)
    figure = Figure(figsize=(4.2 * columns, 3.2 * rows), layout="constrained")
    others = [k for k in swept_keys(frame) if k != key]
    numeric = pd.api.types.is_numeric_dtype(frame[key])
    positions = None if numeric else {value: i for i, value in enumerate(dict.fromkeys(frame[key].astype(str)))}
    for number, metric in enumerate(metrics):
        axes = figure.add_subplot(rows, columns, number + 1)
        for label, group in frame.groupby(["schedule", "cycle", *others], sort=False):
            group = group.sort_values(key) if numeric else group
            x = group[key] if numeric else group[key].astype(str).map(positions)
            axes.plot(x, group[metric], marker="o", label=", ".join(map(str, label)))
        if positions is not None:
            axes.set_xticks(list(positions.values()), list(positions), rotation=20, fontsize=7)
        axes.set(xlabel=key, ylabel=AXIS_LABELS.get(metric, metric))
        axes.grid(True, alpha=0.3)
        if number == 0:
            axes.legend(fontsize=7)
    return _save(figure, path)


def _pareto(frame: pd.DataFrame, path: Path) -> Path:
    from matplotlib.figure import Figure

    figure = Figure(figsize=(7, 4.5), layout="constrained")
    axes = figure.add_subplot()
    runs = frame.dropna(subset=[WOT_COLUMN, "fuel_economy_km_per_l"])
    for label, group in runs.groupby(["schedule", "cycle"], sort=False):
        axes.scatter(group[WOT_COLUMN], group["fuel_economy_km_per_l"], label=", ".join(label))
    time, economy = runs[WOT_COLUMN].to_numpy(), runs["fuel_economy_km_per_l"].to_numpy()
    front = pareto_front(time, economy)
    axes.plot(time[front], economy[front], color="black", linewidth=1, label="Pareto front")
    axes.set(xlabel=AXIS_LABELS[WOT_COLUMN], ylabel=AXIS_LABELS["fuel_economy_km_per_l"],
             title="Fuel economy against acceleration")
    axes.grid(True, alpha=0.3)
    axes.legend(fontsize=8)
    return _save(figure, path)


def _save(figure, path: Path) -> Path:
    with atomic_write(path) as tmp:
        figure.savefig(tmp, format="png", dpi=110)
    return path
