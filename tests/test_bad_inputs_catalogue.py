"""The bad-input catalogue: every case ends in one line naming the setting or the file, exit 2.

Cases cover the data sources (csv, parquet, uci, ros2bag), recording files, model archives and
the tracking store, each with damaged files (missing, a folder, a FIFO, ``/dev/zero``, empty,
a 2 GB sparse file, binary garbage, another file's text, overlong lines, NUL bytes), their
data sanity (millisecond stamps read as seconds, a row at t = -1e9 s, times of 1e300, degrees
labelled radians, a cut last line...) and their config values. Each case asserts: exit code 2,
one line, no traceback, the setting or file named, no line of the file's content (nor the
marker every damaged file holds) in the message, and a bounded peak memory.

The cases run in a few subprocesses, each under an address-space limit (``RLIMIT_AS``, so a
reader that allocates without bound fails its case), several cases per process through the
same error path as the CLI (``robodiag.cli.report``; the CLI cases through ``cli.main``). A
per-case alarm names a case that would hang instead of hanging the suite.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import resource
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

TESTS = Path(__file__).resolve().parent
#: In every damaged file; never in a message (no token rule lets it through: it sits
#: between ':' characters).
MARKER = "ZQXJ7"
SECRET = ("root:x:0:0:ZQXJ7-root:/root:/bin/bash\n"
          "daemon:x:1:1:ZQXJ7-daemon:/usr/sbin:/usr/sbin/nologin\n"
          "admin:$6$ZQXJ7saltsalt$hashhashhash:19000:0:99999:7:::\n")
ADDRESS_SPACE = 2 * 1024**3  # bytes a batch process may map (interpreter, numpy, pyarrow...)
PEAK_RSS = 1024**3  # bytes of resident memory after all cases of a batch
CASE_SECONDS = 60  # the alarm that ends a hanging case (not a time measurement)


@dataclass
class Case:
    """One bad input: what to run, what the message must name."""

    kind: str  # source, npz, archive, store, cli
    payload: Any  # data map / path / argv, with {d} for the files folder
    fragments: list[str]
    content: list[str] = field(default_factory=list)  # files whose lines must not appear
    limits: dict | None = None  # robot joint limits (degrees) for source cases


CSV_MAP = {"name": "csv", "path": "{d}/good.csv", "run": "cycle", "label": "label", "time": "t",
           "sample_time": 0.01,
           "channels": [{"column": "q{j}", "joints": [1, 2], "kind": "q_fb", "unit": "deg"}]}
PARQUET_MAP = {**CSV_MAP, "name": "parquet", "path": "{d}/good.parquet"}
UCI_MAP = {"name": "uci", "path": "{d}/good.data",
           "channels": [{"column": "Fx", "name": "Fx", "kind": "force", "unit": "raw"}]}
BAG_MAP = {"name": "ros2bag", "path": "{d}/bag", "sample_time": 0.01,
           "channels": [{"field": "position", "element": 0, "kind": "q_fb", "joint": 1}]}
MAPS = {"csv": CSV_MAP, "parquet": PARQUET_MAP, "uci": UCI_MAP, "ros2bag": BAG_MAP}


# ------------------------------------------------------------------------------- the files
def _rows(n: int = 60, t: Callable[[int], float] = lambda i: 0.01 * i,
          q: Callable[[int], float] = lambda i: 0.5 * i) -> list[tuple]:
    return [(t(i), 1, "normal", q(i), 0.25 * i) for i in range(n)]


def _csv(rows: list[tuple], newline_at_end: bool = True) -> str:
    text = "t,cycle,label,q1,q2\n" + "\n".join(",".join(map(_cell, r)) for r in rows)
    return text + ("\n" if newline_at_end else "")


def _cell(v: Any) -> str:
    return repr(v) if isinstance(v, float) else str(v)


def _parquet(path: Path, rows: list[tuple]) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    cols = list(zip(*rows, strict=True))
    pq.write_table(pa.table({"t": np.array(cols[0], float), "cycle": np.array(cols[1]),
                             "label": list(cols[2]), "q1": np.array(cols[3], float),
                             "q2": np.array(cols[4], float)}), path)


def _uci(blocks: list[tuple[str, int]], row: str = "\t-1\t-1\t63\t-3\t-1\t0") -> str:
    return "".join(f"{name}\n" + "\n".join(row for _ in range(n)) + "\n\n\n"
                   for name, n in blocks)


SANITY_ROWS: dict[str, tuple[list[tuple], dict, list[str]]] = {
    # name: (rows, map overrides, fragments)
    "ms_stamps_as_s": (_rows(t=lambda i: 10.0 * i), {},
                       ["look like milliseconds", "time_unit: ms"]),
    "us_stamps_as_s": (_rows(t=lambda i: 1e4 * i), {}, ["look like microseconds"]),
    "s_stamps_as_ms": (_rows(), {"time_unit": "ms"}, ["look like seconds", "time_unit: s"]),
    "row_at_minus_1e9": ([(-1e9, 1, "normal", 0.0, 0.0), *_rows()[1:]], {},
                         ["gap of", "data.sanity.max_gap_share"]),
    "times_1e300": (_rows(t=lambda i: 1e300 * (i + 1)), {}, ["beyond 1e+10 s", "'t'"]),
    "time_nan": ([*_rows()[:5], (math.nan, 1, "normal", 0.0, 0.0), *_rows()[6:]], {},
                 ["'t'", "not finite"]),
    "time_inf": ([*_rows()[:5], (math.inf, 1, "normal", 0.0, 0.0), *_rows()[6:]], {},
                 ["'t'", "not finite"]),
    "ns_epoch_as_s": (_rows(t=lambda i: 1.7e18 + 1e7 * i), {}, ["beyond 1e+10 s"]),
    "half_the_run_missing": ([r for i, r in enumerate(_rows()) if not 10 <= i < 45], {},
                             ["gap of", "max_gap_share"]),
    "degrees_as_rad": (_rows(q=lambda i: 100.0 + i), {"unit_rad": True},
                       ["'q1'", "rad", "data.sanity.joint_limits=false", "max_turns"]),
    "step_far_from_sample_time": (_rows(t=lambda i: 0.3 * i), {},
                                  ["median step", "data.sanity.max_step_ratio=null"]),
}
LIMITED_ROWS = {  # a robot with joint limits of +-170 deg: 200 deg is beyond them
    "beyond_robot_limits": (_rows(q=lambda i: 200.0 if i == 7 else 1.0), {},
                            ["robot joint 1's limits", "-170, 170", "line 9"]),
}


def _long_line_csv() -> bytes:
    return (_csv(_rows(3)) + "1," * (1 << 20) + "\n").encode()


def write_files(d: Path) -> None:
    """Every file the cases read, in folder `d`."""
    (d / "good.csv").write_text(_csv(_rows()))
    _parquet(d / "good.parquet", _rows())
    (d / "good.data").write_text(_uci([("normal", 15), ("collision", 15)]))
    import importlib.util

    spec = importlib.util.spec_from_file_location("catalogue_bags", TESTS / "conftest.py")
    bags = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bags)
    write_joint_state_bag = bags.write_joint_state_bag
    stamps = np.arange(60) * 10_000_000
    write_joint_state_bag(d / "bag", stamps, np.zeros((60, 1)))
    write_joint_state_bag(d / "bag_ms", stamps * 1000, np.zeros((60, 1)))  # 10 s steps
    write_joint_state_bag(d / "bag_deg", stamps, np.full((60, 1), 120.0))
    gap = np.concatenate([stamps[:10], stamps[10:] + 5 * 10**9])
    write_joint_state_bag(d / "bag_gap", gap, np.zeros((60, 1)))
    (d / "secret.txt").write_text(SECRET)
    (d / "empty").write_bytes(b"")
    (d / "folder").mkdir()
    os.mkfifo(d / "fifo")
    with open(d / "sparse", "wb") as fh:
        fh.truncate(2 * 1024**3)  # 2 GiB of holes: no disk space used
    (d / "garbage").write_bytes(bytes(np.random.default_rng(0).integers(0, 256, 4096,
                                                                       dtype=np.uint8))
                                + MARKER.encode())
    (d / "link_to_secret").symlink_to(d / "secret.txt")
    (d / "long_line").write_bytes(b"x" * (3 << 20) + MARKER.encode())
    (d / "nul.txt").write_bytes(b"t,cycle\x00,label,q1,q2\n" + SECRET.encode())
    (d / "latin1.txt").write_bytes("t,cycle,label,q1,q2\n0,1,caf\xe9,1,2\n".encode("latin-1")
                                   + SECRET.encode())
    raw = (d / "good.parquet").read_bytes()
    (d / "truncated.parquet").write_bytes(raw[: len(raw) // 2])
    (d / "truncated.zip").write_bytes(b"PK\x03\x04" + SECRET.encode())
    for name, (rows, _over, _) in {**SANITY_ROWS, **LIMITED_ROWS}.items():
        (d / f"{name}.csv").write_text(_csv(rows))
        _parquet(d / f"{name}.parquet", rows)
    (d / "cut_last_line.csv").write_text(_csv(_rows())[:-4])  # no newline, last value partial
    csv_cases = {
        "secret_header": SECRET,
        "secret_cell": _csv(_rows()).replace("\n0.05,1,normal,2.5,", "\n0.05,1,normal,"
                                              "root:ZQXJ7:0:0:/bin/sh,"),
        "short_cell": _csv(_rows()).replace("\n0.05,1,normal,2.5,", "\n0.05,1,normal,1.5x,"),
        "wrong_field_count": _csv(_rows()).replace("\n0.05,1,normal,2.5,1.25",
                                                   "\n0.05,1,normal"),
        "header_only": "t,cycle,label,q1,q2\n",
        "semicolons": _csv(_rows()).replace(",", ";"),
        "unclosed_quote": _csv(_rows()).replace("\n0.05,1,normal", '\n0.05,1,"normal'),
        "empty_label": _csv(_rows()).replace("\n0.05,1,normal", "\n0.05,1,"),
        "duplicated_stamp": _csv(_rows()).replace("\n0.05,", "\n0.04,"),
        "nan_value": _csv(_rows()).replace("\n0.05,1,normal,2.5,", "\n0.05,1,normal,nan,"),
        "inf_value": _csv(_rows()).replace("\n0.05,1,normal,2.5,", "\n0.05,1,normal,inf,"),
        "blank_header": "\n" + _csv(_rows()),
        "one_row": _csv(_rows(1)),
        "mixed_labels": _csv(_rows()).replace("\n0.05,1,normal", "\n0.05,1,other"),
    }
    for name, text in csv_cases.items():
        (d / f"{name}.csv").write_text(text)
    (d / "long_row.csv").write_bytes(_long_line_csv())
    uci_cases = {
        "uci_short_block": _uci([("normal", 15), ("collision", 14)]),
        "uci_secret_class": _uci([("root:x:0:0:ZQXJ7-root:/root:/bin/bash", 14)]),
        "uci_numbers_first": "\t1\t2\t3\t4\t5\t6\n" + _uci([("normal", 15)]),
        "uci_seven_values": _uci([("normal", 15)], row="\t1\t2\t3\t4\t5\t6\t7"),
        "uci_word_value": _uci([("normal", 15)], row="\t1\t2\t3\t4\tfive\t6"),
        "uci_blank": "\n\n   \n",
        "uci_unknown_class": _uci([("normal", 15), ("meteor", 15)]),
    }
    for name, text in uci_cases.items():
        (d / f"{name}.data").write_text(text)
    (d / "uci_latin1.data").write_bytes(_uci([("caf\xe9", 15)]).encode("latin-1"))
    (d / "uci_nul.data").write_bytes(b"normal\x00\n" + SECRET.encode())
    from robodiag.recording import ChannelSpec, Recording, make_labels

    rec = Recording(np.zeros((2, 50, 1)), (ChannelSpec("q_fb_1", "q_fb", 1, "rad"),), 0.001,
                    make_labels(2))
    rec.save(d / "good.npz")
    Recording(np.zeros((2, 1, 1)), rec.channels, 0.001, make_labels(2)).save(d / "one.npz")
    (d / "store_garbage.db").write_text(SECRET)


# ------------------------------------------------------------------------------- the cases
def _file_damage(path_key: str) -> dict[str, tuple[str, list[str], list[str]]]:
    """Damaged files any reader must refuse: (path, fragments, content files)."""
    return {
        "missing": ("{d}/no_such_file", ["no_such_file", "does not exist"], []),
        "folder": ("{d}/folder", ["folder"], []),
        "fifo": ("{d}/fifo", ["fifo", "not a regular file"], []),
        "dev_zero": ("/dev/zero", ["/dev/zero", "not a regular file"], []),
        "dev_null": ("/dev/null", ["/dev/null", "not a regular file"], []),
        "empty": ("{d}/empty", ["empty", "0 bytes"], []),
        "sparse_2gb": ("{d}/sparse", ["sparse", "2 GiB", "limit"], []),
        "garbage": ("{d}/garbage", ["garbage"], ["garbage"]),
        "secret_text": ("{d}/secret.txt", ["secret.txt"], ["secret.txt"]),
        "symlink_to_secret": ("{d}/link_to_secret", ["link_to_secret"], ["secret.txt"]),
        "long_line": ("{d}/long_line", ["long_line"], []),
        "nul_bytes": ("{d}/nul.txt", ["nul.txt"], ["secret.txt"]),
        "latin1": ("{d}/latin1.txt", ["latin1.txt"], ["secret.txt"]),
        "zip_stub": ("{d}/truncated.zip", ["truncated.zip"], ["secret.txt"]),
    }


def build_cases() -> dict[str, Case]:
    cases: dict[str, Case] = {}
    # damaged files, for every reader
    for source, base in MAPS.items():
        for name, (path, frags, content) in _file_damage("path").items():
            if source == "ros2bag" and name == "folder":
                frags = ["folder", "without metadata.yaml"]
            cases[f"{source}/file/{name}"] = Case("source", {**base, "path": path}, frags,
                                                  content)
    for name, (path, frags, content) in _file_damage("path").items():
        npz_frags = ["sparse", "not an NPZ"] if name == "sparse_2gb" else frags  # the CLI
        cases[f"recording/file/{name}"] = Case("npz", path, npz_frags, content)  # limits size
        if name not in ("garbage", "secret_text", "symlink_to_secret", "long_line",
                        "nul_bytes", "latin1", "zip_stub"):  # past the file checks: a skops read
            cases[f"model_archive/file/{name}"] = Case("archive", path, frags, content)
        if name not in ("missing", "dev_zero", "dev_null", "sparse_2gb", "long_line"):
            store_frags = {"folder": ["tracking.path", "is a folder"],
                           "fifo": ["tracking.path", "not a regular file"],
                           "empty": ["empty", "0 bytes", "runs it held are gone"],
                           "symlink_to_secret": ["secret.txt"]}.get(name, [Path(path).name])
            cases[f"tracking_store/file/{name}"] = Case("store", path, store_frags, content)
    cases["recording/one_sample"] = Case("npz", "{d}/one.npz", ["one.npz", ">= 2 samples"])
    cases["tracking_store/garbage_text"] = Case("store", "{d}/store_garbage.db",
                                                ["store_garbage.db", "not an SQLite database"],
                                                ["secret.txt"])
    cases["parquet/truncated"] = Case("source", {**PARQUET_MAP,
                                                 "path": "{d}/truncated.parquet"},
                                      ["truncated.parquet", "cannot be read"])
    # data sanity: csv and parquet
    for table, base in (("csv", CSV_MAP), ("parquet", PARQUET_MAP)):
        for name, (_, over, frags) in SANITY_ROWS.items():
            node = {**base, "path": f"{{d}}/{name}.{table}",
                    **{k: v for k, v in over.items() if k != "unit_rad"}}
            if over.get("unit_rad"):
                node["channels"] = [{**base["channels"][0], "unit": "rad"}]
            cases[f"{table}/sanity/{name}"] = Case("source", node, [f"{name}.{table}", *frags])
        for name, (_, _, frags) in LIMITED_ROWS.items():
            if table == "parquet":
                frags = [f.replace("line 9", "row 7") for f in frags]
            cases[f"{table}/sanity/{name}"] = Case(
                "source", {**base, "path": f"{{d}}/{name}.{table}"}, [f"{name}.{table}", *frags],
                limits={1: (-170, 170), 2: (-170, 170)})
    cases["csv/sanity/cut_last_line"] = Case(
        "source", {**CSV_MAP, "path": "{d}/cut_last_line.csv"},
        ["cut_last_line.csv", "line 61", "does not end with a newline",
         "data.sanity.complete_lines=false"])
    bag_sanity = {"bag_ms": ["median step", "max_step_ratio"],
                  "bag_deg": ["position", "data.sanity.joint_limits=false"],
                  "bag_gap": ["gap of", "max_gap_share"]}
    for name, frags in bag_sanity.items():
        cases[f"ros2bag/sanity/{name}"] = Case("source", {**BAG_MAP, "path": f"{{d}}/{name}"},
                                               [name, *frags])
    # csv content
    content = {
        "secret_header": (["secret_header.csv", "missing", "header (line 1)"], True),
        "secret_cell": (["secret_cell.csv", "column 'q1' line 7", "is not a number"], True),
        "short_cell": (["short_cell.csv", "'1.5x' is not a number"], False),
        "wrong_field_count": (["wrong_field_count.csv", "line 7", "3 field(s), expected 5"],
                              False),
        "header_only": (["header_only.csv", "is empty (line 2)"], False),
        "semicolons": (["semicolons.csv", "missing", "data.channels"], False),
        "unclosed_quote": (["unclosed_quote.csv"], False),
        "empty_label": (["empty_label.csv", "'label' is empty at line 7"], False),
        "duplicated_stamp": (["duplicated_stamp.csv", "duplicated time stamp",
                              "data.duplicates"], False),
        "nan_value": (["nan_value.csv", "'q1' at line 7", "not finite"], False),
        "inf_value": (["inf_value.csv", "'q1' at line 7", "not finite"], False),
        "blank_header": (["blank_header.csv", "no header"], False),
        "one_row": (["one_row.csv", ">= 2 samples"], False),
        "mixed_labels": (["mixed_labels.csv", "a run must have one label"], False),
        "long_row": (["long_row.csv", "longer than 1 MiB"], False),
    }
    for name, (frags, secret) in content.items():
        cases[f"csv/content/{name}"] = Case("source", {**CSV_MAP, "path": f"{{d}}/{name}.csv"},
                                            frags, [f"{name}.csv"] if secret else [])
    cases["csv/content/label_not_in_classes"] = Case(
        "source", {**CSV_MAP, "classes": {"other": "x"}}, ["good.csv", "not in data.classes"])
    cases["csv/content/too_many_samples"] = Case(
        "source", {**CSV_MAP, "samples": 1000}, ["good.csv", "1000 wanted (data.samples)"])
    cases["csv/content/max_gap"] = Case(
        "source", {**CSV_MAP, "path": "{d}/half_the_run_missing.csv", "max_gap": 0.05,
                   "sanity": {"max_gap_share": None}}, ["half_the_run_missing.csv",
                                                        "exceeds data.max_gap"])
    cases["csv/content/tiny_file_limit"] = Case(
        "source", {**CSV_MAP, "max_file_mb": 0.001}, ["good.csv", "data.max_file_mb"])
    uci = {
        "uci_short_block": ["line 19", "instance 2 ('collision') has 14 rows", "expected 15"],
        "uci_secret_class": ["line 1", "instance 1 (a 37-character value) has 14 rows"],
        "uci_numbers_first": ["line 1", "numbers before any class line"],
        "uci_seven_values": ["line 2", "7 values, expected 6"],
        "uci_word_value": ["line 2", "'five' is not a number"],
        "uci_blank": ["is empty"],
        "uci_latin1": ["line 1", "not ASCII"],
        "uci_nul": ["line 1", "NUL bytes"],
    }
    for name, frags in uci.items():
        cases[f"uci/content/{name}"] = Case("source", {**UCI_MAP, "path": f"{{d}}/{name}.data"},
                                            [f"{name}.data", *frags],
                                            ["secret.txt"] if name == "uci_nul" else
                                            [f"{name}.data"] if "secret" in name else [])
    cases["uci/content/unknown_class"] = Case(
        "source", {**UCI_MAP, "path": "{d}/uci_unknown_class.data",
                   "classes": {"normal": "normal", "collision": "collision"}},
        ["uci_unknown_class.data", "'meteor'", "not in data.classes"])
    cases["ros2bag/content/no_topic"] = Case("source", {**BAG_MAP, "topic": "/nothing"},
                                             ["bag", "has no topic /nothing"])
    cases["ros2bag/content/no_field"] = Case(
        "source", {**BAG_MAP, "channels": [{"field": "torque", "element": 0, "kind": "tau_fb",
                                            "joint": 1}]}, ["bag", "'torque'", "does not exist"])
    cases["ros2bag/content/no_joint"] = Case(
        "source", {**BAG_MAP, "channels": [{"field": "position", "element": "elbow",
                                            "kind": "q_fb", "joint": 1}]},
        ["bag", "joint 'elbow' is not in"])
    cases["ros2bag/content/element_out_of_range"] = Case(
        "source", {**BAG_MAP, "channels": [{"field": "position", "element": 5, "kind": "q_fb",
                                            "joint": 1}]}, ["bag", "has 1 elements"])
    cases.update(_config_cases())
    cases.update(_cli_cases())
    return cases


def _config_cases() -> dict[str, Case]:
    """Bad values of every source setting (refused when the source is built, before I/O)."""
    common: dict[str, tuple[Any, list[str]]] = {
        "sample_time=-1": (("sample_time", -1.0), ["sample_time", "> 0"]),
        "sample_time=0": (("sample_time", 0.0), ["sample_time", "> 0"]),
        "sample_time=text": (("sample_time", "fast"), ["sample_time"]),
        "classes=text": (("classes", "x"), ["classes"]),
        "normal=text": (("normal", "normal"), ["normal"]),
        "channels=empty": (("channels", []), ["channels"]),
        "channels=text": (("channels", "q"), ["channels"]),
        "channels=[1]": (("channels", [1]), ["channels[0]"]),
        "sanity=text": (("sanity", "off"), ["sanity"]),
        "sanity.unknown": (("sanity", {"gaps": 1}), ["sanity", "gaps"]),
        "sanity.max_gap_share=-1": (("sanity", {"max_gap_share": -1}),
                                    ["sanity.max_gap_share"]),
        "sanity.max_gap_share=nan": (("sanity", {"max_gap_share": math.nan}),
                                     ["sanity.max_gap_share"]),
        "sanity.max_gap_share=text": (("sanity", {"max_gap_share": "a"}),
                                      ["sanity.max_gap_share"]),
        "sanity.max_step_ratio=0.5": (("sanity", {"max_step_ratio": 0.5}),
                                      ["sanity.max_step_ratio", "> 1"]),
        "sanity.joint_limits=yes": (("sanity", {"joint_limits": "yes"}),
                                    ["sanity.joint_limits", "true or false"]),
        "sanity.complete_lines=1": (("sanity", {"complete_lines": 1}),
                                    ["sanity.complete_lines"]),
        "sanity.max_turns=0": (("sanity", {"max_turns": 0}), ["sanity.max_turns"]),
        "sanity.limit_margin_deg=-1": (("sanity", {"limit_margin_deg": -1}),
                                       ["sanity.limit_margin_deg", ">= 0"]),
        "max_file_mb=0": (("max_file_mb", 0), ["max_file_mb"]),
        "max_file_mb=-1": (("max_file_mb", -1), ["max_file_mb"]),
        "max_file_mb=inf": (("max_file_mb", math.inf), ["max_file_mb"]),
        "max_file_mb=true": (("max_file_mb", True), ["max_file_mb"]),
        "unknown_parameter": (("colour", "red"), ["colour"]),
    }
    timing = {
        "samples=0": (("samples", 0), ["samples", ">= 1"]),
        "samples=-5": (("samples", -5), ["samples"]),
        "duplicates=maybe": (("duplicates", "maybe"), ["duplicates", "'maybe'"]),
        "gap_factor=1": (("gap_factor", 1.0), ["gap_factor", "> 1"]),
        "gap_factor=0.5": (("gap_factor", 0.5), ["gap_factor"]),
        "max_gap=0": (("max_gap", 0.0), ["max_gap", "> 0"]),
        "max_gap=-1": (("max_gap", -1.0), ["max_gap"]),
    }
    tables = {
        "time_unit=min": (("time_unit", "min"), ["time_unit", "'min'"]),
        "time_unit=sec": (("time_unit", "sec"), ["time_unit", "'sec'"]),
    }
    channel = {
        "kind=speed": ({"kind": "speed"}, ["channels[0]", "'speed'"]),
        "joint=0": ({"joint": 0, "joints": None}, ["channels[0]"]),
        "joint=text": ({"joint": "one", "joints": None}, ["channels[0]"]),
        "unit=furlong": ({"unit": "furlong"}, ["channels[0]", "'furlong'"]),
        "scale=0": ({"scale": 0}, ["channels[0]", "scale"]),
        "unknown_key": ({"colour": "red"}, ["channels[0]", "colour"]),
    }
    csv_only = {
        "delimiter=empty": (("delimiter", ""), ["data.delimiter"]),
        "delimiter=;;": (("delimiter", ";;"), ["data.delimiter"]),
        "delimiter=newline": (("delimiter", "\n"), ["data.delimiter"]),
        "delimiter=quote": (("delimiter", '"'), ["data.delimiter"]),
    }
    cases: dict[str, Case] = {}
    for source, base in MAPS.items():
        groups = dict(common)
        if source != "uci":
            groups.update(timing)
        if source in ("csv", "parquet"):
            groups.update(tables)
        if source == "csv":
            groups.update(csv_only)
        for name, ((key, value), frags) in groups.items():
            if source == "uci" and key == "sample_time" and isinstance(value, str):
                continue
            cases[f"{source}/config/{name}"] = Case("source", {**base, key: value}, frags)
        for name, (entry, frags) in channel.items():
            first = {**base["channels"][0], **entry}
            first = {k: v for k, v in first.items() if v is not None}
            if source == "uci" and "joint" in entry:
                continue
            cases[f"{source}/config/channel_{name}"] = Case("source",
                                                            {**base, "channels": [first]},
                                                            frags)
    cases["uci/config/problem=lp9"] = Case("source", {k: v for k, v in UCI_MAP.items()
                                                      if k != "path"} | {"problem": "lp9"},
                                           ["data.problem", "'lp9'"])
    cases["uci/config/column=Fw"] = Case(
        "source", {**UCI_MAP, "channels": [{"column": "Fw", "kind": "force", "unit": "raw"}]},
        ["data.channels", "Fw"])
    cases["ros2bag/config/time=wall"] = Case("source", {**BAG_MAP, "time": "wall"},
                                             ["data.time", "'wall'"])
    cases["ros2bag/config/labels_count"] = Case("source", {**BAG_MAP, "labels": ["a", "b"]},
                                                ["data.labels", "2 classes for 1 bags"])
    cases["ros2bag/config/no_bags"] = Case("source", {**BAG_MAP, "path": []}, ["data.path"])
    for name, (cfg, frags) in {
        "backend=mongo": ({"backend": "mongo"}, ["tracking.backend", "'mongo'"]),
        "server_without_uri": ({"backend": "server"}, ["tracking.uri"]),
        "server_file_uri": ({"backend": "server", "uri": "file:///tmp/x"}, ["tracking.uri"]),
        "experiment_too_long": ({"experiment": "x" * 600}, ["tracking.experiment", "600"]),
        "stale_after_hours=-1": ({"stale_after_hours": -1}, ["tracking.stale_after_hours"]),
        "stale_after_hours=nan": ({"stale_after_hours": math.nan},
                                  ["tracking.stale_after_hours"]),
    }.items():
        cases[f"tracking/config/{name}"] = Case("settings", cfg, frags)
    return cases


def _cli_cases() -> dict[str, Case]:
    """The same files through the whole CLI (`robodiag.cli.main`, in-process)."""
    base = ["+robot=beagle2", "+stage=detect", "quiet=true"]
    none = [*base, "tracking=none"]
    return {
        "cli/tracking.path=folder": Case("cli", [*base, "tracking.path={d}/folder"],
                                         ["tracking.path", "is a folder"]),
        "cli/tracking.path=empty": Case("cli", [*base, "tracking.path={d}/empty"],
                                        ["empty", "0 bytes"]),
        "cli/tracking.path=fifo": Case("cli", [*base, "tracking.path={d}/fifo"],
                                       ["tracking.path", "not a regular file"]),
        "cli/acquire.path=fifo": Case("cli", [*none, "acquire.path={d}/fifo"],
                                      ["fifo", "not a regular file"]),
        "cli/acquire.path=dev_zero": Case("cli", [*none, "acquire.path=/dev/zero"],
                                          ["/dev/zero", "not a regular file"]),
        "cli/acquire.path=secret": Case("cli", [*none, "acquire.path={d}/secret.txt"],
                                        ["secret.txt"], ["secret.txt"]),
        "cli/acquire.path=link_to_secret": Case("cli", [*none,
                                                        "acquire.path={d}/link_to_secret"],
                                                ["link_to_secret"], ["secret.txt"]),
    }


CASES = build_cases()


# ------------------------------------------------------------------------ running one case
def _fill(value: Any, d: str) -> Any:
    if isinstance(value, str):
        return value.replace("{d}", d)
    if isinstance(value, list):
        return [_fill(v, d) for v in value]
    if isinstance(value, dict):
        return {k: _fill(v, d) for k, v in value.items()}
    return value


class _Version:
    run_id = None
    tags: dict = {}


def _act(case: Case, d: str, run_dir: str) -> int:
    """Run one case the way the CLI would; its exit code (the message goes to stderr)."""
    from robodiag import cli

    payload = _fill(case.payload, d)
    if case.kind == "cli":
        return cli.main([*payload, f"hydra.run.dir={run_dir}"])
    try:
        if case.kind == "source":
            from robodiag.registry import create_from_config

            source = create_from_config("source", payload, "'data'")
            if case.limits:
                source.joint_limits_ = {j: (math.radians(lo), math.radians(hi))
                                        for j, (lo, hi) in case.limits.items()}
            source.read()
        elif case.kind == "npz":
            from robodiag.recording import Recording

            Recording.load(payload)
        elif case.kind == "archive":
            from robodiag import model_digest

            model_digest.verify(None, _Version(), Path(payload), "model 'm' version 1")
        elif case.kind == "store":
            from robodiag.tracking import prepare_store

            prepare_store({"backend": "sqlite", "path": payload, "experiment": "catalogue"})
        elif case.kind == "settings":
            from robodiag.tracking import check_settings

            check_settings(payload)
        else:
            raise AssertionError(case.kind)
    except BaseException as exc:  # noqa: BLE001 - what the CLI would print, and its code
        if isinstance(exc, KeyboardInterrupt):
            raise
        return cli.report(exc)
    return 0


class _Hang(BaseException):
    pass


def _alarm(signum: int, frame: Any) -> None:
    raise _Hang()


def run_batch(names: list[str], d: str, out: str) -> None:
    """Run `names` in this process, tuned as the command tunes its own; write {name: {code,
    err}} and the peak RSS to `out`."""
    from robodiag.command_tuning import tune_for_command

    tune_for_command()
    from robodiag import app

    signal.signal(signal.SIGALRM, _alarm)
    results: dict[str, Any] = {}
    for i, name in enumerate(names):
        err = io.StringIO()
        cpu = time.process_time()
        app.cli_mode = False
        signal.alarm(CASE_SECONDS)
        try:
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                code = _act(CASES[name], d, f"{d}/runs/{i}")
        except _Hang:
            code, err = -1, io.StringIO(f"hung for {CASE_SECONDS} s")
        except BaseException as exc:  # noqa: BLE001 - a case that escaped the CLI's path
            code, err = -2, io.StringIO(f"{type(exc).__name__}: {exc}")
        finally:
            signal.alarm(0)
        results[name] = {"code": code, "err": err.getvalue(), "cpu": time.process_time() - cpu}
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    Path(out).write_text(json.dumps({"results": results, "peak_rss": peak}))


# ------------------------------------------------------------------------------ the tests
def _limit() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Every case's outcome: the cases run in two subprocesses at once."""
    d = tmp_path_factory.mktemp("catalogue")
    write_files(d)
    # the readers' cases in one process, those that import MLflow and Hydra in the other
    heavy = {"cli", "store", "settings"}
    batches = [sorted(n for n, c in CASES.items() if c.kind not in heavy),
               sorted(n for n, c in CASES.items() if c.kind in heavy)]
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    env["PYTHONPATH"] = os.pathsep.join([str(TESTS), *sys.path])
    procs = []
    for b, names in enumerate(batches):
        out = d / f"batch{b}.json"
        code = ("import sys, test_bad_inputs_catalogue as c; "
                "c.run_batch(sys.argv[1].split('|'), sys.argv[2], sys.argv[3])")
        procs.append((out, subprocess.Popen(
            [sys.executable, "-c", code, "|".join(names), str(d), str(out)],
            cwd=d, env=env, preexec_fn=_limit, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True)))
    merged: dict[str, Any] = {"peak_rss": 0, "results": {}, "files": d}
    for out, proc in procs:
        stdout, stderr = proc.communicate(timeout=CASE_SECONDS * len(CASES))
        assert proc.returncode == 0, stderr[-3000:]
        batch = json.loads(out.read_text())
        merged["results"].update(batch["results"])
        merged["peak_rss"] = max(merged["peak_rss"], batch["peak_rss"])
    return merged


def test_the_catalogue_has_at_least_250_cases() -> None:
    assert len(CASES) >= 250, len(CASES)
    sources = {name.split("/")[0] for name in CASES}
    assert {"csv", "parquet", "uci", "ros2bag", "recording", "model_archive",
            "tracking_store", "tracking", "cli"} <= sources


def test_the_peak_memory_of_every_batch_is_bounded(outcomes) -> None:
    assert outcomes["peak_rss"] < PEAK_RSS, outcomes["peak_rss"]


def _content_lines(files: list[str], d: Path) -> list[str]:
    lines = [MARKER]
    for name in files:
        raw = (d / name).read_bytes()[: 1 << 20]
        lines += [ln.strip() for ln in raw.decode("utf-8", "replace").splitlines()
                  if len(ln.strip()) >= 12]
    return lines


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_input(name: str, outcomes) -> None:
    case = CASES[name]
    got = outcomes["results"][name]
    err = got["err"]
    assert got["code"] == 2, err
    assert "Traceback" not in err, err
    assert len(err.strip().splitlines()) == 1, err
    d = outcomes["files"]
    for fragment in case.fragments:
        assert _fill(fragment, str(d)) in err, err
    for line in _content_lines(case.content, d):
        assert line not in err, f"the message echoes the file: {line!r} in {err}"


if __name__ == "__main__":  # python tests/test_bad_inputs_catalogue.py: the count
    print(len(CASES))
