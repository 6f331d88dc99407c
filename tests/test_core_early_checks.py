"""Values that can be judged from the config fail before anything runs.

Each case: exit 2, one line naming the key, within 2 s of starting the process, no run dir,
no tracking store opened (so no FAILED run), no stage started (so no simulation).
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

CASES = {
    "negative cycle count": ("acquire.cycles=-1", "acquire.cycles"),
    "unknown reaction": ("reaction.joint=stop", "reaction.joint"),
    "missing recording file": ("acquire.path=/no/such/recording.npz", "acquire.path"),
    "joint 5 on the 3-joint arm": ("fault.faults.0.joint=5", "joint 5"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_judged_before_anything_runs(name, tmp_path):
    override, fragment = CASES[name]
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    started = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "robodiag", "+robot=beagle2", "+stage=detect",
                           override], cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=60)
    seconds = time.perf_counter() - started
    err = proc.stderr.strip()
    assert proc.returncode == 2, err
    assert len(err.splitlines()) == 1 and fragment in err, err
    assert "running" not in err  # no stage started
    assert not (tmp_path / "outputs").exists()  # no run dir, no store, no FAILED run
    assert seconds < 2.0, f"{seconds:.2f} s"
