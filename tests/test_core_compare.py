"""+stage=compare: the leaderboard names what differs between runs, filters, ranks, refuses."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import toy_plugins  # noqa: F401  (registers the toy plugins)

import robodiag
from robodiag.errors import ConfigError
from robodiag.leaderboard import (
    RunRow,
    differing_keys,
    hidden_note,
    parse_where,
    ranked,
    render,
    table,
)

CONF = str(Path(__file__).resolve().parent / "conf")


def test_differing_keys_choices_first_and_noise_left_out():
    rows = [RunRow("a", "", "FINISHED", {"bounds": "kinematic", "bounds.name": "kinematic",
                                         "seed": "1", "tracking.path": "x"}, {"m": 1.0}),
            RunRow("b", "", "FINISHED", {"bounds": "dynamic", "bounds.name": "dynamic",
                                         "seed": "1", "tracking.path": "y"}, {"m": 2.0})]
    assert differing_keys(rows) == ["bounds"]
    assert [r.run_id for r in ranked(rows, "m")] == ["b", "a"]
    assert parse_where("bounds:dynamic") == {"bounds": "dynamic"}
    assert parse_where(["fault:none", "spc.judge=mpca"]) == {"fault": "none", "spc.judge": "mpca"}
    with pytest.raises(ConfigError, match="key:value"):
        parse_where("dynamic")


def test_compare_shows_the_differing_setting_filters_and_refuses_unknown_metrics(tmp_path):
    store = [f"tracking.path={tmp_path / 'm.db'}", f"tracking.artifacts={tmp_path / 'art'}"]
    base = ["--config-dir", CONF, *store, "quiet=true"]
    for n in (3, 5):
        robodiag.run([*base, "+robot=toy", "+stage=acquire", f"ext.toy.n={n}",
                      f"hydra.run.dir={tmp_path / f'run{n}'}"])
    cmp = [*base, "+stage=compare", "compare.robot=toy", f"hydra.run.dir={tmp_path / 'cmp'}"]
    summary = robodiag.run([*cmp, "compare.metric=n"])
    assert summary["leaderboard_runs"] == 2 and summary["differing_keys"] == ["ext.toy.n"]
    text = (tmp_path / "cmp" / "stages" / "compare" / "files" / "output.txt").read_text()
    header, best, second = text.splitlines()[:3]
    cols = header.split()
    assert cols[:4] == ["run", "stage", "status", "n"] and "toy.n" in cols
    assert best.split()[1:4] == ["acquire", "finished", "5"]
    assert best.split()[cols.index("toy.n")] == "5" and second.split()[cols.index("toy.n")] == "3"
    assert max(len(line) for line in text.splitlines()) <= 100
    files = tmp_path / "cmp" / "stages" / "compare" / "files"
    assert (files / "compare_n.png").is_file()
    table = json.loads((files / "leaderboard.json").read_text())
    assert [row["config"]["ext.toy.n"] for row in table] == ["5", "3"]
    summary = robodiag.run([*cmp, "compare.where=ext.toy.n:3"])
    assert summary["leaderboard_runs"] == 1
    with pytest.raises(ConfigError, match=r"compare.metric 'nope'.*available: .*\bn\b"):
        robodiag.run([*cmp, "compare.metric=nope"])


def test_status_and_metric_stay_when_many_keys_differ():
    """Run, stage, status and the metric come first and are never cut; the differing keys
    that do not fit are named, in a few lines, under the table."""
    keys = {f"group{i}.setting_with_a_long_name": f"value_{i}" for i in range(40)}
    rows = [RunRow(f"{n:032x}", "", "FINISHED", {k: f"{v}_{n}" for k, v in keys.items()},
                   {"accuracy": 0.5 + n / 10, "seconds": 1.0}, "evaluate") for n in range(3)]
    header, cells, differ = table(ranked(rows, "accuracy"), "accuracy")
    lines, kept = render(header, cells, fixed=4)
    assert lines[0].split()[:4] == ["run", "stage", "status", "accuracy"]
    assert lines[1].split()[1:4] == ["evaluate", "finished", "0.7"]
    assert all(len(line) <= 100 for line in lines) and 4 < len(kept) < len(header)
    hidden = [k for i, k in enumerate(differ) if 4 + i not in kept]
    note = hidden_note(hidden)
    assert 1 <= len(note) <= 3 and all(len(line) <= 100 for line in note)
    assert f"{len(hidden)} more keys" in note[0]
