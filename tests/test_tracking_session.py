"""A long tracked session into one store: no artifact bytes are stored twice, and a warm detect
adds under 50 KiB of artifacts (its run records go to the database, whose growth is printed).

Slow (minutes: a small fleet trained, dozens of twin runs and two sweeps):
``python -m pytest -m slow tests/test_tracking_session.py -s`` prints the figures.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

import robodiag

#: small cycle counts: the session is about what is stored, not about the verdicts
SMALL = ["+robot=delta_drv90l", "fleet=small", "acquire.reference_cycles=12", "acquire.cycles=2",
         "acquire.diagnostic.current=2", "train.model_name=session-fleet", "quiet=true"]
FAULTS = {"none": "fault=none", "friction": "fault=friction_j5",
          "belt": "fault=belt_looseness_j5"}
#: files below this size (run records, small JSON) may repeat; the large artifacts may not
MIN_BYTES = 1024


def stored(root: Path) -> dict[tuple[int, int], Path]:
    """Each file stored under `root` once per inode (hard links are one stored copy)."""
    files: dict[tuple[int, int], Path] = {}
    for path in root.rglob("*"):
        if path.is_file() and not path.is_symlink():
            st = path.stat()
            files.setdefault((st.st_dev, st.st_ino), path)
    return files


def artifact_bytes(root: Path) -> int:
    """What the artifact store holds on disk: its files, each inode once."""
    return sum(p.stat().st_size for p in stored(root).values())


def database_bytes(db: Path) -> int:
    """The run records' database on disk (with its write-ahead log, if any)."""
    return sum(p.stat().st_size for p in (db, Path(f"{db}-wal")) if p.is_file())


def duplicates(files: dict[tuple[int, int], Path]) -> dict[str, list[Path]]:
    """Content digest -> the stored copies of it, for contents stored more than once."""
    by_content: dict[str, list[Path]] = defaultdict(list)
    for path in files.values():
        if path.stat().st_size >= MIN_BYTES:
            by_content[hashlib.sha256(path.read_bytes()).hexdigest()].append(path)
    return {digest: paths for digest, paths in by_content.items() if len(paths) > 1}


@pytest.mark.slow
def test_a_long_session_stores_each_artifact_once(tmp_path):
    art, db = tmp_path / "store" / "art", tmp_path / "store" / "mlflow.db"
    store = [f"tracking.path={db}", f"tracking.artifacts={art}"]
    jobs: list[dict] = []

    def run(name: str, *args: str) -> dict:
        summary = robodiag.run([*SMALL, *store, *args, f"hydra.run.dir={tmp_path / name}"])
        jobs.append(summary)
        return summary

    def sweep(name: str, *args: str) -> None:
        env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
        sweep_dir = tmp_path / name
        done = subprocess.run([sys.executable, "-m", "robodiag", "-m", *SMALL, *store, *args,
                               f"hydra.sweep.dir={sweep_dir}"], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=3000)
        assert done.returncode == 0, done.stderr[-3000:]
        found = [json.loads(p.read_text()) for p in sorted(sweep_dir.glob("*/summary.json"))]
        assert found, done.stdout[-2000:]
        jobs.extend(found)

    assert run("train", "+stage=train")["model_version"] == 1
    run("evaluate", "+stage=evaluate")  # the same fleet: its simulation is reused
    seeds = (1, 2, 3, 4)
    for seed in seeds:  # cold detects (a fault's alarm is diagnosed)
        for fault in ("none", "friction"):
            run(f"detect-{seed}-{fault}", "+stage=detect", f"acquire.seed={seed}",
                FAULTS[fault])
    for seed in seeds[:2]:  # health evaluation and diagnosis of the whole robot
        run(f"health-{seed}", "+stage=health", f"acquire.seed={seed}", FAULTS["belt"])
        run(f"diagnose-{seed}", "+stage=diagnose", f"acquire.seed={seed}", FAULTS["friction"])
    for seed in seeds:  # the same detects again, warm
        for fault in ("none", "friction"):
            run(f"warm-{seed}-{fault}", "+stage=detect", f"acquire.seed={seed}", FAULTS[fault])
    for seed in seeds[:2]:  # other cycle counts: the diagnostic operations are reused
        run(f"cycles-{seed}", "+stage=diagnose", f"acquire.seed={seed}", FAULTS["friction"],
            "acquire.cycles=3")
    sweep("sweep-faults", "+stage=detect", "acquire.seed=1",
          "fault=none,friction_j5,belt_looseness_j5")
    sweep("sweep-health", "+stage=health", "acquire.seed=1,2", FAULTS["belt"])
    assert all(s["status"] == "finished" for s in jobs)
    cycles = [s for s in jobs if "cycles-" in s["run_dir"]]
    assert all(s["stages"]["acquire_current"]["reused"] for s in cycles)

    files = stored(art)
    twice = duplicates(files)
    before = artifact_bytes(art), database_bytes(db)
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{db}")
    experiment = client.get_experiment_by_name("robodiag").experiment_id
    mlflow_runs = len(client.search_runs([experiment], max_results=50000))
    # one more warm detect: every stage reused; its run records go to the database
    warm = run("warm-extra", "+stage=detect", "acquire.seed=1", FAULTS["none"])
    added, records = artifact_bytes(art) - before[0], database_bytes(db) - before[1]
    large = sum(1 for p in files.values() if p.stat().st_size >= MIN_BYTES)
    print(f"\nsession: {len(jobs) - 1} robodiag jobs, {mlflow_runs} MLflow runs; artifacts "
          f"{before[0] / 2**20:.1f} MiB in {len(files)} files ({large} of >= {MIN_BYTES} B), "
          f"database {before[1] / 2**20:.1f} MiB; {len(twice)} contents stored twice; a warm "
          f"detect added {added / 1024:.1f} KiB of artifacts and {records / 1024:.1f} KiB of "
          f"database ({len(warm['run_ids'])} run records)")
    assert mlflow_runs >= 75 and len(jobs) - 1 >= 25
    assert not twice, {d[:12]: [str(p.relative_to(art)) for p in ps] for d, ps in twice.items()}
    assert all(info["reused"] for info in warm["stages"].values())
    assert added < 50 * 1024
