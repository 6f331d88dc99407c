"""Disk use: a warm run adds only its small records, never copies of reused artifacts."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import robodiag
from robodiag.registry import get_stage


def _size(root: Path) -> int:
    """Bytes on disk under `root`, each hard-linked file counted once."""
    seen, total = set(), 0
    for folder, _, files in os.walk(root):
        for name in files:
            st = os.lstat(os.path.join(folder, name))
            if (st.st_dev, st.st_ino) not in seen:
                seen.add((st.st_dev, st.st_ino))
                total += st.st_blocks * 512
    return total


@pytest.mark.slow
def test_twenty_warm_detect_runs_grow_outputs_by_less_than_1_mb_each(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    args = ["+robot=delta_drv90l", "+stage=detect", "quiet=true"]
    robodiag.run(args)  # cold: computes and stores acquire, baseline and detect once
    before = _size(tmp_path / "outputs")
    growth = []
    for _ in range(20):
        summary = robodiag.run(args)
        # every stage whose results can be reused is (the detection's diagnose follow-up,
        # ``cache=False``, classifies the current robot on every run)
        assert all(info["reused"] or not get_stage(info["plugin"]).cache
                   for info in summary["stages"].values()), summary["stages"]
        after = _size(tmp_path / "outputs")
        growth.append(after - before)
        before = after
    print(f"outputs/ growth per warm run: max {max(growth) / 1e6:.3f} MB, "
          f"mean {sum(growth) / len(growth) / 1e6:.3f} MB")
    assert max(growth) < 1_000_000, growth
    assert not list((tmp_path / "outputs" / "runs").rglob(".reused"))
