"""Bad config input: one line, exit 2, the key or file named, no traceback, before any work.

Config-dir YAML that would crash or hang the config loader (duplicate keys, other encodings,
malformed headers, recursive aliases, alias bombs), settings whose old messages misled, and
values judged against the component's own constraints before any stage starts.
"""

from __future__ import annotations

import pytest

from robodiag.cli import main

BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{n}: &{n} [{', '.join([f'*{p}'] * 9)}]\n"
    for p, n in zip("abcdefgh", "bcdefghi", strict=True))

#: name -> (files of the config dir, extra argv, fragments the message must hold)
CASES = {
    "duplicate keys": ({"robot/dup.yaml": "robot:\n  name: a\n  name: b\n"}, ["+robot=dup"],
                       ["robot/dup.yaml", "duplicate key 'name'", "line 3"]),
    "not UTF-8": ({"robot/latin.yaml": "robot:\n  name: caf\xe9\n"}, ["+robot=latin"],
                  ["robot/latin.yaml", "not UTF-8"]),
    "header with three words": ({"robot/hdr.yaml": "# @package a b c\nx: 1\n"},
                                ["+robot=hdr"], ["robot/hdr.yaml", "# @package <name>"]),
    "recursive alias": ({"robot/loop.yaml": "robot: &a\n  name: x\n  self: *a\n"},
                        ["+robot=loop"], ["robot/loop.yaml", "refers to itself"]),
    "alias fan-out": ({"robot/bomb.yaml": BOMB}, ["+robot=bomb"],
                      ["robot/bomb.yaml", "YAML aliases"]),
    "not YAML": ({"robot/bad.yaml": "robot: [unclosed\n"}, ["+robot=bad"],
                 ["robot/bad.yaml", "not valid YAML"]),
    "experiment name of 9000 characters": ({}, ["+robot=beagle2", "tracking.experiment="
                                                + "x" * 9000],
                                           ["tracking.experiment", "at most 500"]),
    "compare.max_runs=1e8": ({}, ["+stage=compare", "compare.max_runs=100000000"],
                             ["compare.max_runs", "50000"]),
    "classifier.C=-1": ({}, ["+robot=delta_drv90l", "+stage=train", "classifier=svm_ovo",
                                             "classifier.C=-1"],
                        ["'classifier'", "'C' parameter of SVC", "range (0.0, inf]"]),
    "classifier.kernel=evil": ({}, ["+robot=delta_drv90l", "+stage=train",
                                    "classifier=svm_ovo", "classifier.kernel=evil"],
                               ["'classifier'", "'kernel' parameter of SVC", "'evil'"]),
    "knn n_neighbors=0": ({}, ["+robot=delta_drv90l", "+stage=train", "classifier=knn",
                               "classifier.n_neighbors=0"], ["'n_neighbors' parameter"]),
    "quiet=2": ({}, ["+robot=beagle2", "quiet=2"], ["quiet=2", "true or false"]),
    "force=yes": ({}, ["+robot=beagle2", "force=yes"], ["force=yes", "true or false"]),
    "a boolean from a config file": ({"robot/q.yaml": "# @package _global_\ndefaults:\n"
                                      "  - /robot/beagle2@_here_\nquiet: 2\n"},
                                     ["+robot=q"], ["robot/q", "quiet", "true or false"]),
    "chart.n=0": ({}, ["+robot=delta_drv90l", "+stage=detect", "chart.n=0"],
                  ["chart.n", "2..10"]),
    "unknown flag": ({}, ["--frobnicate"], ["--frobnicate"]),
    "abbreviated flag": ({}, ["--multi", "+robot=beagle2"], ["--multi"]),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_config_input_is_one_line(name, tmp_path, capsys, monkeypatch):
    files, argv, fragments = CASES[name]
    conf = tmp_path / "conf"
    for rel, text in files.items():
        (conf / rel).parent.mkdir(parents=True, exist_ok=True)
        (conf / rel).write_bytes(text.encode("latin-1" if "latin" in rel else "utf-8"))
    conf.mkdir(exist_ok=True)
    monkeypatch.chdir(tmp_path)
    stage = [] if any(a.startswith("+stage") for a in argv) else ["+stage=detect"]
    code = main(["--config-dir", str(conf), *argv, *stage, f"tracking.path={tmp_path}/m.db",
                 f"hydra.run.dir={tmp_path}/run"])
    out, err = capsys.readouterr()
    err = err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, err
    # before any work: no stage started (it would say so), no run dir, no store
    assert "running" not in out + err and "simulated" not in out + err
    assert not (tmp_path / "run").exists() and not (tmp_path / "m.db").exists()
