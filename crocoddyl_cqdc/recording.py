"""A run's time series, written as it goes.

`SeriesWriter` appends one row per sample to a CSV file (a header line of
flattened column names, e.g. ``q[3]`` or ``tactile[1,2]``) and flushes it
every `flush_period` seconds of simulated time, so a run that is killed
keeps everything up to its last flush. `arrays()` stacks what was appended
into one array per field (for metrics and replays), and `save_npz` writes
them to a compressed NPZ at the end of a run.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import IO

import numpy as np


class SeriesWriter:
    """Rows of named arrays at increasing times; CSV as it goes, NPZ at the end."""

    def __init__(self, path: Path | str | None, flush_period: float = 1.0) -> None:
        self.path = None if path is None else Path(path)
        self.flush_period = float(flush_period)
        self._file: IO[str] | None = None
        self._writer = None
        self._fields: dict[str, tuple[int, ...]] = {}
        self._rows: dict[str, list[np.ndarray]] = {}
        self._last_flush = -np.inf

    def append(self, t: float, **fields: np.ndarray | float) -> None:
        """One sample at time ``t`` [s]; every call must give the same fields and shapes."""
        values = {"t": np.asarray(float(t))} | {k: np.asarray(v, dtype=float) for k, v in fields.items()}
        if not self._fields:
            self._fields = {name: value.shape for name, value in values.items()}
            self._rows = {name: [] for name in values}
            self._open()
        elif values.keys() != self._fields.keys() or any(
                values[name].shape != shape for name, shape in self._fields.items()):
            raise ValueError("SeriesWriter.append: fields or shapes differ from the first row: "
                             f"{ {k: v.shape for k, v in values.items()} } vs {self._fields}")
        for name, value in values.items():
            self._rows[name].append(value.copy())
        if self._writer is not None:
            self._writer.writerow(np.concatenate([v.ravel() for v in values.values()]).tolist())
            if t - self._last_flush >= self.flush_period:
                self.flush()
                self._last_flush = t

    def _open(self) -> None:
        if self.path is None:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = self.path.open("w", newline="")
        self._writer = csv.writer(self._file)
        header = []
        for name, shape in self._fields.items():
            if shape == ():
                header.append(name)
            else:
                header += [f"{name}[{','.join(map(str, index))}]" for index in np.ndindex(shape)]
        self._writer.writerow(header)

    def flush(self) -> None:
        if self._file is not None:
            self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
            self._writer = None

    def __len__(self) -> int:
        return len(self._rows.get("t", ()))

    def arrays(self) -> dict[str, np.ndarray]:
        """One stacked array per field (rows first); empty if nothing was appended."""
        return {name: np.array(rows) for name, rows in self._rows.items()}

    def save_npz(self, path: Path | str, **extra: np.ndarray) -> Path:
        path = Path(path)
        np.savez_compressed(path, **self.arrays(), **extra)
        return path


def read_series_csv(path: Path | str) -> dict[str, np.ndarray]:
    """Read back a `SeriesWriter` CSV (flattened columns regrouped by field name)."""
    with Path(path).open(newline="") as file:
        reader = csv.reader(file)
        header = next(reader)
        data = np.array([[float(x) for x in row] for row in reader])
    data = data.reshape(-1, len(header))
    out: dict[str, list[int]] = {}
    for column, name in enumerate(header):
        out.setdefault(name.split("[")[0], []).append(column)
    return {name: data[:, columns] if len(columns) > 1 else data[:, columns[0]]
            for name, columns in out.items()}
