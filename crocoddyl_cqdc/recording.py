"""A run's series, streamed to disk as it goes: memory stays flat with duration.

`SeriesWriter` keeps the rows of one chunk (a second of a 100 Hz loop) and
appends each full chunk to a NumPy ``.npy`` file of one structured record per
row (``timeseries.npy``: fields ``t``, ``q``, ``tactile``, ...), then the
plans to ``plans.npy`` the same way. The file's header is rewritten after
each chunk, so the file holds whole rows only whenever a run ends: killed,
interrupted or finished. Binary float64 is exact (the metrics read what the
run computed, to the bit) and about a third of the size of the same numbers
as CSV text.

Read a series with ``numpy.load(path)`` (``data["q"]`` is a (T, nq) array;
``pandas.DataFrame(read_series(path)["slip"])`` for a table) or chunk by
chunk with `iter_series`, which is how the metrics read long runs.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from pathlib import Path
from typing import IO

import numpy as np

_HEADER_BYTES = 4096
"""Fixed size of a series file's header: the row count can change in place."""


def _header(dtype: np.dtype, rows: int) -> bytes:
    """A version 2.0 ``.npy`` header of ``rows`` records, padded to `_HEADER_BYTES`."""
    text = repr({"descr": np.lib.format.dtype_to_descr(dtype), "fortran_order": False,
                 "shape": (rows,)})
    magic = np.lib.format.magic(2, 0)
    length = _HEADER_BYTES - len(magic) - 4
    if len(text) + 1 > length:
        raise ValueError(f"a series row has too many fields for a {_HEADER_BYTES}-byte header")
    return magic + struct.pack("<I", length) + (text.ljust(length - 1) + "\n").encode("latin1")


class _Table:
    """Rows of one structured dtype: buffered a chunk at a time, appended to a file."""

    def __init__(self, path: Path | None, chunk_rows: int) -> None:
        self.path = path
        self.chunk_rows = chunk_rows
        self.dtype: np.dtype | None = None
        self.rows = 0  # rows written (to the file, or to `_chunks` without one)
        self._buffer: np.ndarray | None = None
        self._filled = 0
        self._file: IO[bytes] | None = None
        self._chunks: list[np.ndarray] = []  # without a file: the run is kept in memory

    def append(self, values: dict[str, np.ndarray]) -> None:
        if self.dtype is None:
            self.dtype = np.dtype([(name, "<f8", value.shape) for name, value in values.items()])
            self._buffer = np.zeros(self.chunk_rows, self.dtype)
            if self.path is not None:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self._file = self.path.open("wb")
                self._file.write(_header(self.dtype, 0))
        elif values.keys() != set(self.dtype.names) or any(
                values[name].shape != self.dtype[name].shape for name in self.dtype.names):
            raise ValueError("a series row's fields or shapes differ from the first row's: "
                             f"{ {k: v.shape for k, v in values.items()} } vs "
                             f"{ {n: self.dtype[n].shape for n in self.dtype.names} }")
        row = self._buffer[self._filled]
        for name, value in values.items():
            row[name] = value
        self._filled += 1  # the row counts once it is whole
        if self._filled == self.chunk_rows:
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows, then the header that counts them."""
        if self._filled == 0:
            return
        chunk = self._buffer[:self._filled]
        if self._file is None:
            self._chunks.append(chunk.copy())
        else:
            self._file.seek(0, 2)
            self._file.write(chunk.tobytes())
            self._file.seek(0)
            self._file.write(_header(self.dtype, self.rows + self._filled))
            self._file.flush()
        self.rows += self._filled
        self._filled = 0

    def close(self) -> None:
        self.flush()
        if self._file is not None:
            self._file.close()
            self._file = None

    def __len__(self) -> int:
        """Rows appended: written and buffered."""
        return self.rows + self._filled

    def arrays(self) -> dict[str, np.ndarray]:
        """The whole table, one array per field (read back from the file if there is one)."""
        if self.dtype is None:
            return {}
        if self.path is not None:
            return read_series(self.path)
        data = np.concatenate([*self._chunks, self._buffer[:self._filled]])
        return {name: data[name] for name in self.dtype.names}

    def chunks(self, rows: int) -> Iterator[np.ndarray]:
        """The table's rows, ``rows`` at a time."""
        if self.dtype is None:
            return
        if self.path is not None:
            yield from iter_series(self.path, rows)
            return
        data = np.concatenate([*self._chunks, self._buffer[:self._filled]])
        for start in range(0, len(data), rows):
            yield data[start:start + rows]


class SeriesWriter:
    """The per-tick rows and the plans of one run, written as they come.

    With ``folder`` None nothing is written and the run is kept in memory.
    Every `append` must give the same fields and shapes; so must every plan.
    """

    SERIES_FILE = "timeseries.npy"
    PLANS_FILE = "plans.npy"

    def __init__(self, folder: Path | str | None, chunk_rows: int = 100) -> None:
        folder = None if folder is None else Path(folder)
        self.folder = folder
        self.series = _Table(None if folder is None else folder / self.SERIES_FILE, chunk_rows)
        self.plans = _Table(None if folder is None else folder / self.PLANS_FILE, chunk_rows)

    def append(self, t: float, **fields: np.ndarray | float) -> None:
        """One row at time ``t`` [s]."""
        self.series.append({"t": np.asarray(float(t))}
                           | {k: np.asarray(v, dtype=float) for k, v in fields.items()})

    def add_plan(self, plan) -> None:
        """One plan (`MPCResult`): its time, knots, forces, signed distances at its first two
        knots, solver figures and the object wrench it was made with."""
        self.plans.append({"t": np.asarray(float(plan.t)), "xs": np.asarray(plan.xs),
                           "forces": np.asarray(plan.forces),
                           "phi0": np.asarray(plan.phi[0], dtype=float),
                           "phi1": np.asarray(plan.phi[min(1, len(plan.phi) - 1)], dtype=float),
                           "cost": np.asarray(float(plan.cost)),
                           "iterations": np.asarray(float(plan.iterations)),
                           "solve_time": np.asarray(float(plan.solve_time)),
                           "object_wrench": np.asarray(plan.object_wrench, dtype=float)})

    def flush(self) -> None:
        self.series.flush()
        self.plans.flush()

    def close(self) -> None:
        self.series.close()
        self.plans.close()

    def __len__(self) -> int:
        return len(self.series)

    def arrays(self) -> dict[str, np.ndarray]:
        """The whole series, one array per field (rows first); empty if nothing was appended."""
        return self.series.arrays()


def read_series(path: Path | str) -> dict[str, np.ndarray]:
    """A series file as one array per field."""
    data = np.load(Path(path))
    return {name: data[name] for name in data.dtype.names}


def iter_series(path: Path | str, rows: int = 10_000) -> Iterator[np.ndarray]:
    """A series file's records, ``rows`` at a time, read (not mapped) so that a long
    run's file never sits in the process's memory."""
    with Path(path).open("rb") as file:
        if np.lib.format.read_magic(file) != (2, 0):
            raise ValueError(f"{path}: not a series file (npy format 2.0)")
        shape, _, dtype = np.lib.format.read_array_header_2_0(file)
        remaining = shape[0]
        while remaining > 0:
            count = min(rows, remaining)
            chunk = np.fromfile(file, dtype=dtype, count=count)
            if chunk.size < count:
                raise ValueError(f"{path}: {remaining} records announced, the file ends early")
            remaining -= count
            yield chunk
