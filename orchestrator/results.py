"""The result of a run and its files (CSV, Parquet, MAT).

Signals stay in SI units in every file (plots, in ``orchestrator.plots``, convert and say so).
Every writer goes through ``orchestrator.atomic.atomic_write``, so a failed write leaves
nothing half-written behind.
"""

from __future__ import annotations

import csv
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

import orchestrator
from orchestrator.atomic import atomic_write

_PARQUET_KEY = b"driveline"
_MAT_NAME = "result"


@dataclass(eq=False)
class Result:
    """Signals over time: ``signals`` has a ``time`` column (s) and one per ``component.port``."""

    signals: pd.DataFrame
    units: dict[str, str] = field(default_factory=dict)
    metadata: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if "time" not in self.signals.columns:
            raise ValueError("a result needs a 'time' column")
        self.units = {"time": "s", **self.units}

    @property
    def complete(self) -> bool:
        """False for the partial result of a run that stopped on an error."""
        return bool(self.metadata.get("complete", False))

    def to_pandas(self) -> pd.DataFrame:
        """The signals: ``time`` (s) and one SI column per ``component.port`` (units in ``units``)."""
        return self.signals

    def __repr__(self) -> str:
        time = self.signals["time"]
        span = f"{time.iloc[0]:g}..{time.iloc[-1]:g} s" if len(time) else "no samples"
        return (f"Result({len(time)} samples x {len(self.signals.columns) - 1} signals, {span}, "
                f"{'complete' if self.complete else 'incomplete'})")

    def write(self, path: str | Path) -> Path:
        """Write in the format the suffix names: ``.csv``, ``.parquet`` or ``.mat``."""
        return _by_suffix(path, {".csv": self.write_csv, ".parquet": self.write_parquet, ".mat": self.write_mat})(path)

    def write_csv(self, path: str | Path, quoted_header: bool = False) -> Path:
        """Plain CSV, ``time`` first; units and metadata go to ``<stem>.meta.json`` beside it.

        ``quoted_header``: names in double quotes, as in the FMI cross-check format (FMPy's ``write_csv``).
        """
        path = Path(path)
        sidecar = _json({"units": self.units, "metadata": self.metadata})
        with atomic_write(path) as data_tmp, atomic_write(_sidecar_path(path)) as meta_tmp:
            self._time_first().to_csv(data_tmp, index=False,
                                      quoting=csv.QUOTE_NONNUMERIC if quoted_header else csv.QUOTE_MINIMAL)
            meta_tmp.write_text(sidecar, encoding="utf-8")
        return path

    def write_parquet(self, path: str | Path) -> Path:
        """Parquet with units and metadata in the schema metadata."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        path = Path(path)
        table = pa.Table.from_pandas(self._time_first(), preserve_index=False)
        extra = {_PARQUET_KEY: _json({"units": self.units, "metadata": self.metadata}).encode()}
        table = table.replace_schema_metadata({**(table.schema.metadata or {}), **extra})
        with atomic_write(path) as tmp:
            pq.write_table(table, tmp)
        return path

    def write_mat(self, path: str | Path, variable: str = _MAT_NAME) -> Path:
        """MATLAB/Simulink "Structure with time" in variable ``variable``.

        ``time`` is a column vector; ``signals`` a 1xN struct array with ``values``
        (column), ``label`` (``component.port``), ``dimensions``, ``blockName``
        (the component) and, beyond Simulink's fields, ``unit``. The struct's
        ``metadata`` field holds the metadata as JSON text.
        """
        from scipy.io import savemat

        path = Path(path)
        names = [c for c in self.signals.columns if c != "time"]
        fields = [("values", object), ("label", object), ("dimensions", object), ("blockName", object), ("unit", object)]
        signals = np.zeros((1, len(names)), dtype=fields)
        for i, name in enumerate(names):
            values = self.signals[name].to_numpy(dtype=float).reshape(-1, 1)
            signals[0, i] = (values, name, 1.0, name.partition(".")[0], self.units.get(name, ""))
        struct = {
            "time": self.signals["time"].to_numpy(dtype=float).reshape(-1, 1),
            "signals": signals,
            "blockName": "driveline",
            "metadata": _json(self.metadata),
        }
        with atomic_write(path) as tmp:
            savemat(tmp, {variable: struct}, do_compression=True)
        return path

    def _time_first(self) -> pd.DataFrame:
        return self.signals[["time", *(c for c in self.signals.columns if c != "time")]]


def read_result(path: str | Path) -> Result:
    """Read a result written by ``Result.write_*``, or a Simulink structure-with-time MAT file."""
    return _by_suffix(path, {".csv": _read_csv, ".parquet": _read_parquet, ".mat": _read_mat})(Path(path))


def package_versions() -> dict[str, str | None]:
    """Versions of Python and the packages a run's numbers depend on."""
    versions: dict[str, str | None] = {"python": sys.version.split()[0], "orchestrator": orchestrator.__version__}
    for package in ("numpy", "scipy", "pandas", "fmpy"):
        try:
            versions[package] = importlib_metadata.version(package)
        except importlib_metadata.PackageNotFoundError:
            versions[package] = None
    return versions


def _read_csv(path: Path) -> Result:
    signals = pd.read_csv(path, engine="pyarrow")  # correctly rounded floats on every pandas
    sidecar = _sidecar_path(path)
    extra = json.loads(sidecar.read_text(encoding="utf-8")) if sidecar.exists() else {}
    return Result(signals, extra.get("units", {}), extra.get("metadata", {}))


def _read_parquet(path: Path) -> Result:
    import pyarrow.parquet as pq

    table = pq.read_table(path)
    extra = json.loads((table.schema.metadata or {}).get(_PARQUET_KEY, b"{}"))
    return Result(table.to_pandas(), extra.get("units", {}), extra.get("metadata", {}))


def _read_mat(path: Path) -> Result:
    from scipy.io import loadmat
    from scipy.io.matlab import MatReadError

    try:
        variables = loadmat(path, squeeze_me=False, struct_as_record=True)
    except MatReadError as error:
        raise ValueError(f"not a MATLAB MAT file ({error})") from None
    structs = [
        value[0, 0]
        for name, value in variables.items()
        if not name.startswith("__") and value.dtype.names and {"time", "signals"} <= set(value.dtype.names)
    ]
    if not structs:
        raise ValueError(f"{path}: no structure with time (a struct with 'time' and 'signals' fields) in this MAT file")
    struct = structs[0]
    time = np.asarray(struct["time"], dtype=float).ravel()
    if time.size == 0:
        raise ValueError(f"{path}: the structure has an empty 'time'; log it as 'Structure with time'")
    columns: dict[str, np.ndarray] = {"time": time}
    units = {"time": "s"}
    names = struct["signals"].dtype.names
    for i, signal in enumerate(struct["signals"].ravel()):
        values = np.asarray(signal["values"], dtype=float)
        if values.ndim != 2 or values.shape[0] != time.size:
            raise ValueError(f"{path}: signal {i + 1} has values of shape {values.shape}, not (len(time), width)")
        label = _mat_text(signal["label"]) if "label" in names else ""
        label = label or (_mat_text(signal["blockName"]) if "blockName" in names else "") or f"signal{i + 1}"
        labels = [label] if values.shape[1] == 1 else [f"{label}[{j + 1}]" for j in range(values.shape[1])]
        for j, column in enumerate(labels):
            columns[column] = values[:, j]
            if "unit" in names:
                units[column] = _mat_text(signal["unit"])
    fields = struct.dtype.names
    extra = json.loads(_mat_text(struct["metadata"])) if "metadata" in fields else {}
    return Result(pd.DataFrame(columns), units, extra)


def _mat_text(value: np.ndarray) -> str:
    return "".join(np.asarray(value).ravel().tolist())


def _by_suffix(path: str | Path, choices: dict[str, Callable[..., Any]]) -> Callable[..., Any]:
    suffix = Path(path).suffix.lower()
    if suffix not in choices:
        raise ValueError(f"{path}: unknown result format {suffix!r}; use one of {', '.join(choices)}")
    return choices[suffix]


def _sidecar_path(path: Path) -> Path:
    return path.with_name(f"{path.stem}.meta.json")


def _json(value: Any) -> str:
    return json.dumps(value, indent=2, default=_json_default)


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"metadata value {value!r} of type {type(value).__name__} cannot be stored as JSON")
