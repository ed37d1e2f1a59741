"""The recorder streams a run to disk: whole rows at any time, memory flat with duration."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from crocoddyl_cqdc.recording import SeriesWriter, iter_series, read_series

ROW = {"q": np.zeros(23), "v": np.zeros(22), "tactile": np.zeros((4, 3)),
       "planned_forces": np.zeros((4, 3)), "q_d": np.zeros(16), "tau": np.zeros(16)}
"""About the fields of a 100 Hz PyBullet tick (100 floats)."""


def test_writing_a_long_series_keeps_memory_flat(tmp_path) -> None:
    """20 000 rows (200 s at 100 Hz, 16 MB as float64) cost less than 1 MB of memory."""
    writer = SeriesWriter(tmp_path)
    tracemalloc.start()
    for k in range(20_000):
        writer.append(0.01 * k, **ROW)
    writer.close()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 1e6, peak
    assert np.load(tmp_path / "timeseries.npy", mmap_mode="r").shape == (20_000,)


def test_reading_a_series_in_chunks_keeps_memory_flat(tmp_path) -> None:
    writer = SeriesWriter(tmp_path)
    for k in range(20_000):
        writer.append(0.01 * k, **ROW)
    writer.close()
    tracemalloc.start()
    total = 0.0
    for chunk in iter_series(tmp_path / "timeseries.npy", rows=1000):
        total += float(chunk["t"].sum())
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert total == pytest.approx(0.01 * 20_000 * 19_999 / 2)
    assert peak < 3e6, peak  # one chunk of 1000 rows is 0.8 MB


def test_in_memory_series_and_plans() -> None:
    """Without a folder the run is kept in memory, read back the same way."""
    writer = SeriesWriter(None, chunk_rows=7)
    for k in range(20):
        writer.append(0.1 * k, q=np.full(2, k))
    assert len(writer) == 20
    series = writer.arrays()
    np.testing.assert_array_equal(series["q"][:, 0], np.arange(20))
    assert sum(chunk.size for chunk in writer.series.chunks(6)) == 20


def test_a_series_file_is_a_numpy_file(tmp_path) -> None:
    writer = SeriesWriter(tmp_path)
    writer.append(0.0, q=np.arange(3.0), f=np.eye(2))
    writer.close()
    data = read_series(tmp_path / "timeseries.npy")
    np.testing.assert_array_equal(data["q"], [[0.0, 1.0, 2.0]])
    np.testing.assert_array_equal(data["f"], [np.eye(2)])


def test_views_of_a_long_run_keep_a_bounded_number_of_frames(tmp_path) -> None:
    """`view_rows` reads a run's files a chunk at a time and keeps at most REPLAY_FRAMES."""
    from crocoddyl_cqdc.experiments.run import REPLAY_FRAMES, view_rows

    writer = SeriesWriter(tmp_path)
    rows = 3 * REPLAY_FRAMES
    for k in range(rows):  # whole seconds: the times are exact
        t = float(k + 1)
        if k % 5 == 0:
            writer.add_plan(_Plan(float(k)))
        writer.append(t, q=np.full(3, k), phi=np.zeros(4), tactile_true=np.zeros((4, 3)),
                      planned_forces=np.zeros((4, 3)))
    writer.close()
    series, plans = view_rows(tmp_path, float(rows))
    assert REPLAY_FRAMES <= series["t"].size <= REPLAY_FRAMES + 1
    assert series["t"][-1] == rows  # the last row is always drawn
    # each frame gets the knots of the plan made last before it
    last_plan = 5.0 * ((rows - 1) // 5)
    np.testing.assert_array_equal(plans[:, 0, 0], np.minimum(5.0 * np.floor(series["t"] / 5.0), last_plan))


class _Plan:
    """The fields of an `MPCResult` a recorder keeps."""

    def __init__(self, t: float) -> None:
        self.t, self.cost, self.iterations, self.solve_time = t, 0.0, 1, 0.0
        self.xs = np.full((3, 2), t)
        self.forces = np.zeros((2, 4, 3))
        self.phi = np.zeros((2, 4))
        self.object_wrench = np.zeros(6)
