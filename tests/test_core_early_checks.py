"""Values that can be judged from the config fail before anything runs.

Each case: exit 2, one line naming the key, no run dir, no tracking store opened (so no FAILED
run), no stage started (so no simulation). Shown structurally, never by a clock: from the
command line (no run dir, no "running" line) and in-process with every stage function and the
store's set-up replaced by recorders that must stay uncalled.
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys

import pytest

CASES = {
    "negative cycle count": ("acquire.cycles=-1", "acquire.cycles"),
    "unknown reaction": ("reaction.joint=stop", "reaction.joint"),
    "missing recording file": ("acquire.path=/no/such/recording.npz", "acquire.path"),
    "joint 5 on the 3-joint arm": ("fault.faults.0.joint=5", "joint 5"),
}


#: one case in a real process by default; the others' process runs duplicate the in-process
#: test below (the same exit, line and structural checks), so they carry the slow marker
PROCESS_CASES = [name if name == "negative cycle count"
                 else pytest.param(name, marks=pytest.mark.slow) for name in sorted(CASES)]


@pytest.mark.parametrize("name", PROCESS_CASES)
def test_judged_before_anything_runs(name, tmp_path):
    override, fragment = CASES[name]
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    proc = subprocess.run([sys.executable, "-m", "robodiag", "+robot=beagle2", "+stage=detect",
                           override], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=300)
    err = proc.stderr.strip()
    assert proc.returncode == 2, err
    assert len(err.splitlines()) == 1 and fragment in err, err
    assert "running" not in err  # no stage started
    assert not (tmp_path / "outputs").exists()  # no run dir, no store, no FAILED run


@pytest.fixture()
def recorders(monkeypatch):
    """Every registered stage's function and the tracking store's set-up, replaced by
    recorders: the names of what was called."""
    from robodiag import registry, tracking

    registry.load_plugins()
    called: list[str] = []
    for (kind, name), entry in list(registry._entries.items()):
        if kind != "stage":
            continue

        def record(inputs, cfg, ctx, _name=name):
            called.append(_name)
            raise AssertionError(f"stage {_name} ran")

        stage = dataclasses.replace(entry.obj, fn=record)
        monkeypatch.setitem(registry._entries, (kind, name), dataclasses.replace(entry, obj=stage))

    def no_store(*args, **kwargs):
        called.append("tracking store")
        raise AssertionError("the tracking store was opened")

    monkeypatch.setattr(tracking, "prepare_store", no_store)
    return called


@pytest.mark.parametrize("name", sorted(CASES))
def test_no_stage_and_no_store_is_touched(name, recorders, tmp_path, monkeypatch, capsys):
    from robodiag.cli import main

    override, fragment = CASES[name]
    monkeypatch.chdir(tmp_path)
    code = main(["+robot=beagle2", "+stage=detect", override])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and fragment in err, err
    assert "running" not in err and "Traceback" not in err
    assert recorders == []
    assert not (tmp_path / "outputs").exists()


def test_the_recorders_see_a_run(recorders, tmp_path, monkeypatch, capsys):
    """The same recorders do see a valid run (so their silence above means something)."""
    from robodiag.cli import main

    monkeypatch.chdir(tmp_path)
    code = main(["+robot=beagle2", "+stage=detect", "tracking=none"])
    assert code != 0 and recorders and recorders[0] == "sim.acquire"
