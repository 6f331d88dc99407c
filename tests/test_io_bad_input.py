"""Bad real data: one line naming the file, the column or topic and the row; exit 2; no success.

Each case runs ``+stage=acquire`` of a data-only robot (pipeline spc_data) from a user config
dir, with the session's tracking store; afterwards no run of that robot is FINISHED.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import robodiag
from robodiag.errors import DataError

CSV_MAP = {
    "name": "csv", "run": "cycle", "label": "label", "time": "t", "sample_time": 0.01,
    "channels": [{"column": "q{j}", "joints": [1, 2], "kind": "q_fb", "unit": "deg"}],
}


def csv_text(rows: int = 6, dup: bool = False, bad_cell: str | None = None) -> str:
    lines = ["t,cycle,label,q1,q2"]
    for i in range(rows):
        t = 0.01 * (i - 1 if dup and i == 3 else i)
        q1 = bad_cell if bad_cell is not None and i == 3 else f"{i * 0.5:.2f}"
        lines.append(f"{t:.3f},1,normal,{q1},{i * 0.25:.2f}")
    return "\n".join(lines) + "\n"


def write_parquet(path: Path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    n = 200
    pq.write_table(pa.table({"t": np.arange(n) * 0.01, "cycle": np.ones(n, int),
                             "label": ["normal"] * n, "q1": np.zeros(n), "q2": np.zeros(n)}),
                   path)


def uci_text(rows_in_second: int) -> str:
    block = "\n".join("\t-1\t-1\t63\t-3\t-1\t0" for _ in range(15))
    short = "\n".join("\t0\t0\t62\t-3\t-1\t0" for _ in range(rows_in_second))
    return f"normal\n{block}\n\n\ncollision\n{short}\n\n"


def case_files(case: str, tmp: Path) -> tuple[dict, str, list[str]]:
    """(data map, file name, fragments the message must hold) of one bad-input case."""
    if case == "missing column":
        (tmp / "log.csv").write_text(csv_text().replace("q2", "q_two"))
        return {**CSV_MAP, "path": str(tmp / "log.csv")}, "log.csv", ["'q2'", "header (line 1)"]
    if case == "non-numeric cell":
        (tmp / "log.csv").write_text(csv_text(bad_cell="1.5x"))
        return ({**CSV_MAP, "path": str(tmp / "log.csv")}, "log.csv",
                ["column 'q1' line 5", "'1.5x' is not a number"])
    if case == "truncated parquet":
        write_parquet(tmp / "log.parquet")
        raw = (tmp / "log.parquet").read_bytes()
        (tmp / "log.parquet").write_bytes(raw[: len(raw) // 2])
        return ({**CSV_MAP, "name": "parquet", "path": str(tmp / "log.parquet")}, "log.parquet",
                ["cannot be read", "row 0", "truncated"])
    if case == "unreadable bag":
        bag = tmp / "bag"
        bag.mkdir()
        (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: [not, a, bag\n")
        (bag / "bag_0.db3").write_bytes(b"SQLite format 3\x00" + b"\x00" * 40)
        return ({"name": "ros2bag", "path": str(bag), "sample_time": 0.01,
                 "channels": [{"field": "position", "element": 0, "kind": "q_fb", "joint": 1}]},
                "bag", ["topic /joint_states", "message 0", "cannot be read"])
    if case == "duplicated timestamps":
        (tmp / "log.csv").write_text(csv_text(dup=True))
        return ({**CSV_MAP, "path": str(tmp / "log.csv")}, "log.csv",
                ["duplicated time stamp 0.02 s", "'t' at lines 4 and 5", "data.duplicates"])
    if case == "empty file":
        (tmp / "log.csv").write_text("")
        return ({**CSV_MAP, "path": str(tmp / "log.csv")}, "log.csv",
                ["is empty", "header (line 1)", "line 2"])
    if case == "uci block of 14 rows":
        (tmp / "lp.data").write_text(uci_text(14))
        return ({"name": "uci", "path": str(tmp / "lp.data"), "channels": [
            {"column": "Fx", "name": "Fx", "kind": "force", "unit": "raw"}]}, "lp.data",
            ["line 19", "instance 2 ('collision') has 14 rows", "expected 15"])
    raise AssertionError(case)


CASES = ["missing column", "non-numeric cell", "truncated parquet", "unreadable bag",
         "duplicated timestamps", "empty file", "uci block of 14 rows"]


@pytest.mark.parametrize("case", CASES)
def test_bad_real_data_is_one_line_exit_2_and_never_a_success(case, tmp_path, tracking_args,
                                                              run_dir_args, store_dir):
    data, file_name, fragments = case_files(case, tmp_path)
    conf = tmp_path / "conf"
    (conf / "data").mkdir(parents=True)
    (conf / "robot").mkdir()
    (conf / "data" / "bad.yaml").write_text(json.dumps(data))
    robot = f"bad_{case.replace(' ', '_').replace('-', '_')}"
    (conf / "robot" / "bad_arm.yaml").write_text(
        "# @package _global_\ndefaults:\n  - /data: bad\n  - override /pipeline: spc_data\n"
        f"  - _self_\nrobot:\n  name: {robot}\n"
    )
    with pytest.raises(DataError) as caught:
        robodiag.run(["--config-dir", str(conf), "+robot=bad_arm", "+stage=acquire",
                      *tracking_args, *run_dir_args])
    message = str(caught.value)
    assert caught.value.exit_code == 2
    assert "\n" not in message
    assert file_name in message, message
    for fragment in fragments:
        assert fragment in message, message

    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{store_dir / 'mlflow.db'}")
    runs = client.search_runs(
        [e.experiment_id for e in client.search_experiments()],
        filter_string=f"tags.robot = '{robot}'",
    )
    assert runs, "the failed attempt is tracked"
    assert {r.info.status for r in runs} == {"FAILED"}


def test_the_cli_prints_one_line_and_exits_2(tmp_path, capsys, monkeypatch, run_dir_args):
    from robodiag import app, cli

    monkeypatch.setattr(app, "cli_mode", app.cli_mode)  # restored after the test
    data, _, _ = case_files("non-numeric cell", tmp_path)
    conf = tmp_path / "conf"
    (conf / "data").mkdir(parents=True)
    (conf / "robot").mkdir()
    (conf / "data" / "bad.yaml").write_text(json.dumps(data))
    (conf / "robot" / "bad_arm.yaml").write_text(
        "# @package _global_\ndefaults:\n  - /data: bad\n  - override /pipeline: spc_data\n"
        "  - _self_\nrobot:\n  name: bad_cli\n")
    code = cli.main(["--config-dir", str(conf), "+robot=bad_arm", "+stage=detect",
                     "tracking=none", *run_dir_args])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and "column 'q1' line 5" in err[0] and "Traceback" not in err[0]


# ------------------------------------------------------------------ data sanity and opt-outs
def _source(tmp, text: str, **over):
    from robodiag.registry import create_from_config

    (tmp / "log.csv").write_text(text)
    return create_from_config("source", {**CSV_MAP, "path": str(tmp / "log.csv"), **over})


def _lines(t, q=None) -> str:
    q = np.zeros(len(t)) if q is None else q
    return "t,cycle,label,q1,q2\n" + "".join(
        f"{float(ti)!r},1,normal,{float(qi)!r},0.0\n" for ti, qi in zip(t, q, strict=True))


def test_millisecond_stamps_are_refused_and_read_right_with_time_unit_ms(tmp_path):
    text = _lines(np.arange(50) * 10.0)
    with pytest.raises(DataError, match="the stamps look like milliseconds: set time_unit: ms"):
        _source(tmp_path, text).read()
    rec, report = _source(tmp_path, text, time_unit="ms").read()
    assert rec.n_samples == 50 and not report.resampled and rec.sample_time == 0.01


def test_a_long_gap_is_refused_unless_its_check_is_turned_off(tmp_path):
    t = np.concatenate([np.arange(30), np.arange(50, 70)]) * 0.01  # 20 of 70 samples missing
    with pytest.raises(DataError, match=r"between lines 31 and 32 is 30% of its run"):
        _source(tmp_path, _lines(t)).read()
    rec, report = _source(tmp_path, _lines(t), sanity={"max_gap_share": None}).read()
    assert report.gaps == 1 and rec.n_samples == 70  # accepted on request, and reported


def test_a_stamp_at_minus_1e9_s_is_refused_even_with_the_gap_check_off(tmp_path):
    t = np.concatenate([[-1e9], np.arange(1, 50) * 0.01])
    with pytest.raises(DataError, match=r"is 100% of its run .*max_gap_share=null"):
        _source(tmp_path, _lines(t)).read()
    with pytest.raises(DataError, match=r"1e\+11 samples at 0.01 s; resampling 1 run\(s\) "
                                        r"would take 1.46 TiB"):
        _source(tmp_path, _lines(t), sanity={"max_gap_share": None}).read()


def test_degrees_labelled_radians_are_refused_unless_turned_off(tmp_path):
    q = np.full(50, 170.0)  # degrees, but the map says rad
    channels = [{"column": "q{j}", "joints": [1, 2], "kind": "q_fb", "unit": "rad"}]
    text = _lines(np.arange(50) * 0.01, q)
    with pytest.raises(DataError, match=r"'q1' \(q_fb_1\) at line 2 is 170 rad, beyond"):
        _source(tmp_path, text, channels=channels).read()
    rec, _ = _source(tmp_path, text, channels=channels, sanity={"joint_limits": False}).read()
    assert rec.data.max() == 170.0
    rec, _ = _source(tmp_path, text).read()  # the same values as degrees: within 2 turns
    assert np.isclose(rec.data.max(), np.radians(170.0))


def test_the_robot_joint_limits_bound_the_angles(tmp_path):
    from robodiag_io.sanity import robot_joint_limits

    limits = robot_joint_limits({"joints": [{"limits_deg": [-90, 90]}, {}]})
    assert limits == {1: (-np.pi / 2, np.pi / 2)}
    q = np.full(50, 100.0)
    source = _source(tmp_path, _lines(np.arange(50) * 0.01, q))
    source.joint_limits_ = limits
    with pytest.raises(DataError, match=r"robot joint 1's limits \[-90, 90\] deg"):
        source.read()
    source = _source(tmp_path, _lines(np.arange(50) * 0.01, q),
                     sanity={"limit_margin_deg": 15})
    source.joint_limits_ = limits
    assert source.read()[0].n_cycles == 1


def test_a_cut_last_line_is_refused_unless_turned_off(tmp_path):
    text = _lines(np.arange(50) * 0.01)[:-3]  # "0.0\n" cut to "0"
    with pytest.raises(DataError, match=r"last line \(line 51\) does not end with a newline"):
        _source(tmp_path, text).read()
    rec, _ = _source(tmp_path, text, sanity={"complete_lines": False}).read()
    assert rec.n_samples == 50


def test_no_message_quotes_a_line_of_the_file(tmp_path):
    secret = "root:x:0:0:root-secret:/root:/bin/bash"
    for text, pattern in [(secret + "\n", "which has 1 column\\(s\\) \\(a 38-character value\\)"),
                          (_lines(np.arange(5) * 0.01).replace("\n0.02,1,normal,0.0",
                                                               f"\n0.02,1,normal,{secret}"),
                           "line 4: a 38-character value is not a number")]:
        with pytest.raises(DataError, match=pattern) as caught:
            _source(tmp_path, text).read()
        assert "secret" not in str(caught.value)
