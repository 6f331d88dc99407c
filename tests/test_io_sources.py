"""Channel maps, unit conversion, run/label/time handling and resampling of the io sources."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robodiag import registry
from robodiag.errors import ConfigError, DataError


def write_log(path, n_runs: int = 3, n: int = 50, jitter: bool = False, fmt: str = "csv"):
    """A long table: runs of `n` rows, q in deg, current in mA, time in ms, labels per run."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    rng = np.random.default_rng(1)
    run = np.repeat(np.arange(n_runs) + 10, n)
    t_ms = np.tile(np.arange(n) * 4.0, n_runs)
    if jitter:
        t_ms += np.tile(np.concatenate([[0], rng.uniform(-0.5, 0.5, n - 1)]), n_runs)
    q_deg = np.degrees(np.sin(t_ms / 1000.0 * 2 * math.pi)) + run
    i_ma = 1000.0 * np.cos(t_ms / 1000.0) + run
    label = np.where(run == 10, "ok", "worn").astype(object)
    order = rng.permutation(run.size)  # rows out of order: the source sorts them
    table = pa.table({"stamp_ms": t_ms[order], "cycle": run[order], "state": label[order],
                      "J1 angle": q_deg[order], "J1 current": i_ma[order]})
    if fmt == "parquet":
        pq.write_table(table, path)
    else:
        from pyarrow import csv

        csv.write_csv(table, path)
    return path


MAP = [
    {"column": "J1 angle", "kind": "q_fb", "joint": 1, "unit": "deg"},
    {"column": "J1 current", "kind": "current", "joint": 1, "unit": "mA"},
]


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_map_converts_units_and_splits_runs_by_id_and_label(fmt, tmp_path):
    path = write_log(tmp_path / f"log.{fmt}", fmt=fmt)
    src = registry.create("source", fmt, path=str(path), channels=MAP, run="cycle",
                          label="state", time="stamp_ms", time_unit="ms", normal=["ok"])
    rec, report = src.read()
    assert rec.channel_names == ("q_fb_1", "current_1")
    assert [c.unit for c in rec.channels] == ["rad", "A"]
    assert rec.n_cycles == 3 and rec.n_samples == 50 and rec.sample_time == pytest.approx(0.004)
    assert not report.resampled and report.gaps == 0
    t = np.arange(50) * 0.004
    first_seen = list(dict.fromkeys(pa_column(path, fmt, "cycle")))
    assert rec.labels["run"].tolist() == [str(r) for r in first_seen]  # file order
    order = np.argsort(rec.labels["seed"])
    rec = rec.select_cycles(order)
    for k, run in enumerate((10, 11, 12)):
        np.testing.assert_allclose(rec.data[k, :, 0], np.sin(t * 2 * math.pi) + math.radians(run),
                                   atol=1e-12)
        np.testing.assert_allclose(rec.data[k, :, 1], np.cos(t) + run / 1000.0, atol=1e-12)
    assert rec.labels["condition"].tolist() == ["ok", "worn", "worn"]
    assert rec.labels["fault"].tolist() == ["none", "worn", "worn"]


def pa_column(path, fmt: str, name: str) -> list:
    import pyarrow.parquet as pq
    from pyarrow import csv

    table = pq.read_table(path) if fmt == "parquet" else csv.read_csv(path)
    return table.column(name).to_pylist()


def test_jittered_time_is_resampled_onto_the_sample_time(tmp_path):
    path = write_log(tmp_path / "log.parquet", jitter=True, fmt="parquet")
    src = registry.create("source", "parquet", path=str(path), channels=MAP, run="cycle",
                          time="stamp_ms", time_unit="ms", sample_time=0.004)
    rec, report = src.read()
    assert report.resampled and rec.sample_time == 0.004
    t = np.arange(rec.n_samples) * 0.004
    # linear interpolation of sin(2 pi t) between samples <= 4.5 ms apart: error < 3e-4 rad
    err = np.abs(rec.data[0, :, 0] - (np.sin(t * 2 * math.pi) + math.radians(10)))
    assert err.max() < 3e-4


def test_no_time_column_uses_the_sample_time_and_trims_to_the_shortest_run(tmp_path):
    (tmp_path / "log.csv").write_text(
        "run;q\n" + "".join(f"a;{i}\n" for i in range(5)) + "".join(f"b;{i}\n" for i in range(3)))
    src = registry.create("source", "csv", path=str(tmp_path / "log.csv"), delimiter=";",
                          channels=[{"column": "q", "kind": "other", "unit": "counts"}],
                          run="run", sample_time=0.5)
    rec, report = src.read()
    assert rec.data[:, :, 0].tolist() == [[0, 1, 2], [0, 1, 2]]
    assert report.trimmed == 2 and rec.labels["condition"].tolist() == ["unknown"] * 2
    assert rec.channels[0].unit == "counts"


def test_map_errors_name_the_entry():
    with pytest.raises(ConfigError, match=r"channels\[0\]: no conversion from unit 'furlong'"):
        registry.create("source", "csv", path="x.csv",
                        channels=[{"column": "a", "kind": "q_fb", "joint": 1, "unit": "furlong"}])
    with pytest.raises(ConfigError, match=r"channels\[1\]: kind 'angle' is not one of"):
        registry.create("source", "csv", path="x.csv",
                        channels=[MAP[0], {"column": "b", "kind": "angle"}])
    with pytest.raises(ConfigError, match="q_fb_1 given twice"):
        registry.create("source", "csv", path="x.csv", channels=[MAP[0], MAP[0]])
    with pytest.raises(ConfigError, match="duplicates: 'mean' is not one of error, first"):
        registry.create("source", "csv", path="x.csv", channels=MAP, duplicates="mean")


def test_a_run_with_two_labels_and_an_unmapped_class_are_refused(tmp_path):
    (tmp_path / "log.csv").write_text("run,label,q\n1,a,0\n1,a,1\n1,b,2\n")
    src = registry.create("source", "csv", path=str(tmp_path / "log.csv"), run="run",
                          label="label", sample_time=0.1,
                          channels=[{"column": "q", "kind": "other"}])
    with pytest.raises(DataError, match=r"run 1 has 'label' 'a' and 'b' \(at line 4\)"):
        src.read()
    (tmp_path / "log.csv").write_text("run,label,q\n1,a,0\n1,a,1\n2,b,2\n2,b,3\n")
    src = registry.create("source", "csv", path=str(tmp_path / "log.csv"), run="run",
                          label="label", sample_time=0.1, classes={"a": "normal"},
                          channels=[{"column": "q", "kind": "other"}])
    with pytest.raises(DataError, match="'label' value 'b' is not in data.classes"):
        src.read()


def test_an_empty_label_cell_is_named(tmp_path):
    (tmp_path / "log.csv").write_text("run,label,q\n1,a,0\n1,,1\n")
    src = registry.create("source", "csv", path=str(tmp_path / "log.csv"), run="run",
                          label="label", sample_time=0.1,
                          channels=[{"column": "q", "kind": "other"}])
    with pytest.raises(DataError, match="column 'label' is empty at line 3"):
        src.read()


def test_duplicates_first_keeps_the_first_row_and_reports_it_and_max_gap_refuses(tmp_path):
    (tmp_path / "log.csv").write_text(
        "t,q\n0.00,1\n0.01,2\n0.01,9\n0.02,3\n0.03,4\n0.08,9\n0.09,10\n")
    common = {"path": str(tmp_path / "log.csv"), "time": "t", "sample_time": 0.01,
              "channels": [{"column": "q", "kind": "other"}]}
    rec, report = registry.create("source", "csv", duplicates="first",  # a 56 % gap: opt in
                                  sanity={"max_gap_share": None}, **common).read()
    assert report.duplicates == 1 and "1 duplicated time stamp(s) dropped" in report.text()
    assert report.gaps == 1 and report.largest_gap == pytest.approx(0.05)
    assert "lines 6-7" in report.gap_at
    np.testing.assert_allclose(rec.data[0, :, 0], [1, 2, 3, 4, 5, 6, 7, 8, 9, 10], atol=1e-9)
    with pytest.raises(DataError, match=r"gap of 0.05 s in 't' .*exceeds data.max_gap=0.02 s"):
        registry.create("source", "csv", duplicates="first", max_gap=0.02, **common).read()
