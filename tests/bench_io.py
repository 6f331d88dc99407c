"""Read-and-map speed of the io sources, one core: rows (messages) per second into a Recording.

    python -m pytest tests/bench_io.py -m benchmark -s

A 6-axis arm logged at 1 kHz makes 1000 rows (JointState messages) per second, 86.4 M a day.
Each reader is measured against the library it is built on, in the same run: the Parquet
source against ``pyarrow.parquet.read_table`` of the same file, the bag source against rosbags'
reader iterating the same bag's raw messages. The ratios are asserted; rates are printed.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from robodiag import registry

PARQUET_ROWS = 1_000_000
#: The most the source may take, as a multiple of pyarrow reading the same file (it reads,
#: splits 1000 runs, resamples jittered stamps and converts units on top).
PARQUET_RATIO = 15.0
BAG_MESSAGES = 100_000
#: The most the source may take, as a multiple of rosbags iterating the raw messages (it
#: decodes them in one numpy pass and resamples on top).
BAG_RATIO = 4.0


def one_core() -> None:
    import pyarrow as pa

    pa.set_cpu_count(1)
    pa.set_io_thread_count(1)


def best_of(fn, repeats: int = 3) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - start)
    return best, out


@pytest.mark.benchmark
def test_parquet_million_rows_per_second(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    one_core()
    rng = np.random.default_rng(0)
    runs, per_run = 1000, PARQUET_ROWS // 1000
    t = np.tile(np.arange(per_run) * 1e-3, runs) + rng.uniform(-5e-5, 5e-5, PARQUET_ROWS)
    cols = {"time": t, "cycle": np.repeat(np.arange(runs), per_run),
            "label": np.repeat(np.where(np.arange(runs) % 10 == 0, "worn", "normal"), per_run)}
    for j in range(1, 7):
        cols[f"q{j}_deg"] = rng.normal(size=PARQUET_ROWS)
        cols[f"i{j}_mA"] = rng.normal(size=PARQUET_ROWS)
    pq.write_table(pa.table(cols), tmp_path / "big.parquet")
    src = registry.create(
        "source", "parquet", path=str(tmp_path / "big.parquet"), run="cycle", label="label",
        time="time", sample_time=1e-3,
        channels=[{"column": "q{j}_deg", "joints": [1, 2, 3, 4, 5, 6], "kind": "q_fb",
                   "unit": "deg"},
                  {"column": "i{j}_mA", "joints": [1, 2, 3, 4, 5, 6], "kind": "current",
                   "unit": "mA"}])
    seconds, (rec, report) = best_of(src.read)
    floor, _ = best_of(lambda: pq.read_table(tmp_path / "big.parquet"))
    rate = PARQUET_ROWS / seconds
    print(f"\nparquet: {PARQUET_ROWS} rows x 12 channels (1000 runs, jittered time, resampled) "
          f"-> {rec.data.shape} in {seconds:.3f} s = {rate / 1e6:.2f} M rows/s; pyarrow alone "
          f"{floor:.3f} s ({seconds / floor:.1f}x)")
    assert report.resampled and rec.n_cycles == runs
    assert seconds <= PARQUET_RATIO * floor


@pytest.mark.benchmark
def test_ros2_bag_joint_states_per_second(tmp_path, joint_state_bag):
    one_core()
    stamps = np.arange(BAG_MESSAGES, dtype=np.int64) * 1_000_000 + 10**9
    stamps[1:] += np.random.default_rng(1).integers(-50_000, 50_000, BAG_MESSAGES - 1)
    pos = np.random.default_rng(2).normal(size=(BAG_MESSAGES, 6))
    bag = joint_state_bag(tmp_path / "bag", stamps, pos, pos, pos, storage="mcap")
    src = registry.create(
        "source", "ros2bag", path=str(bag), sample_time=1e-3,
        channels=[{"field": f, "element": "joint_{j}", "joints": [1, 2, 3, 4, 5, 6], "kind": k}
                  for f, k in (("position", "q_fb"), ("velocity", "qd_fb"),
                               ("effort", "tau_fb"))])
    seconds, (rec, report) = best_of(src.read)
    floor, _ = best_of(lambda: raw_messages(bag))
    rate = BAG_MESSAGES / seconds
    print(f"\nros2 bag (mcap): {BAG_MESSAGES} JointState messages x 6 joints -> "
          f"{rec.data.shape} in {seconds:.3f} s = {rate / 1e3:.0f} k messages/s; rosbags' "
          f"reader alone {floor:.3f} s ({seconds / floor:.1f}x)")
    assert rec.n_samples == BAG_MESSAGES - 1 or rec.n_samples == BAG_MESSAGES
    assert seconds <= BAG_RATIO * floor


def raw_messages(bag) -> int:
    """The reference: rosbags' reader iterating every raw message of the bag, no decoding."""
    from rosbags.rosbag2 import Reader

    count = 0
    with Reader(bag) as reader:
        for _ in reader.messages():
            count += 1
    return count
