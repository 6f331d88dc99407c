"""+stage=compare: the leaderboard names what differs between runs, filters, ranks, refuses."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import toy_plugins  # noqa: F401  (registers the toy plugins)

import robodiag
from robodiag.errors import ConfigError
from robodiag.leaderboard import RunRow, differing_keys, parse_where, ranked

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
    assert "toy.n" in header and best.split()[1] == "5" and second.split()[1] == "3"
    assert max(len(line) for line in text.splitlines()) <= 100
    files = tmp_path / "cmp" / "stages" / "compare" / "files"
    assert (files / "compare_n.png").is_file()
    table = json.loads((files / "leaderboard.json").read_text())
    assert [row["config"]["ext.toy.n"] for row in table] == ["5", "3"]
    summary = robodiag.run([*cmp, "compare.where=ext.toy.n:3"])
    assert summary["leaderboard_runs"] == 1
    with pytest.raises(ConfigError, match=r"compare.metric 'nope'.*available: .*\bn\b"):
        robodiag.run([*cmp, "compare.metric=nope"])
