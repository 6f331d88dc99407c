"""Start-up benchmark: plugin listing, a warm detect and a new store against the import floor.

Run: python -m pytest tests/bench_core.py -m benchmark -s

Every figure comes from this one run: the import floor (hydra, omegaconf, numpy,
``mlflow.tracking``) is the reference each ratio is taken against; absolute times and the
machine's load are printed.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import pytest

NEW_STORE = """
import sys, time
from robodiag import tracking
import mlflow.tracking
times = []
for n in range(int(sys.argv[2])):
    cfg = {"backend": "sqlite", "path": f"{sys.argv[1]}/s{n}/mlflow.db"}
    start = time.perf_counter()
    tracking.prepare_store(cfg)
    times.append(time.perf_counter() - start)
print(min(times), sorted(times)[len(times) // 2])
"""

MLFLOW_STORE = """
import sys, time
import mlflow.tracking
start = time.perf_counter()
client = mlflow.tracking.MlflowClient(tracking_uri=f"sqlite:///{sys.argv[1]}/reference.db")
client.create_experiment("robodiag")
print(time.perf_counter() - start)
"""


def _env(cache: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    env["ROBODIAG_CACHE"] = str(cache)
    return env


def wall(args: list[str], cwd: Path, env: dict[str, str], repeat: int = 5
         ) -> tuple[float, float]:
    """(best, median) wall seconds of a command."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run(args, cwd=cwd, env=env, check=True, capture_output=True, timeout=300)
        times.append(time.perf_counter() - start)
    return min(times), statistics.median(times)


def stored_bytes(db: Path, artifacts: Path) -> tuple[int, int]:
    """(bytes the store holds: its database and each stored file once, the blocks of its
    files and folders as ``du`` counts them)."""
    seen: set[int] = set()
    size, blocks = db.stat().st_size, db.stat().st_blocks * 512
    for path in artifacts.rglob("*"):
        info = path.lstat()
        blocks += info.st_blocks * 512 if info.st_ino not in seen else 0
        if path.is_file() and info.st_ino not in seen:
            size += info.st_size
        seen.add(info.st_ino)
    return size, blocks


def load() -> str:
    return "load " + " ".join(f"{x:.1f}" for x in os.getloadavg())


@pytest.mark.benchmark
def test_startup_figures(tmp_path):
    py = sys.executable
    env = _env(tmp_path / "cache")
    store = [f"tracking.path={tmp_path / 'mlflow.db'}", f"tracking.artifacts={tmp_path / 'art'}"]
    detect = [py, "-m", "robodiag", "+robot=beagle2", "+stage=detect", *store]
    subprocess.run(detect, cwd=tmp_path, env=env, check=True, capture_output=True,
                   timeout=600)  # cold: computes every stage (and builds the store template)
    print(f"\n{load()} (before)")
    floor = wall([py, "-c", "import hydra, omegaconf, numpy, mlflow.tracking"], tmp_path, env)
    listing = wall([py, "-m", "robodiag", "+stage=plugins"], tmp_path, env)
    warm = wall(detect, tmp_path, env)
    made = subprocess.run([py, "-c", NEW_STORE, str(tmp_path / "new"), "5"], cwd=tmp_path,
                          env=env, check=True, capture_output=True, text=True, timeout=300)
    new_store = tuple(float(x) for x in made.stdout.split())
    migrated = subprocess.run([py, "-c", MLFLOW_STORE, str(tmp_path)], cwd=tmp_path, env=env,
                              check=True, capture_output=True, text=True, timeout=300)
    migration = float(migrated.stdout.split()[-1])
    print(f"{load()} (after)")
    print(f"import floor (hydra, omegaconf, numpy, mlflow) best {floor[0]:.2f} s, "
          f"median {floor[1]:.2f} s")
    print(f"+stage=plugins                      best {listing[0]:.2f} s, median {listing[1]:.2f} s "
          f"({listing[0] / floor[0]:.2f}x the import floor)")
    print(f"warm +robot=beagle2 +stage=detect   best {warm[0]:.2f} s, median {warm[1]:.2f} s "
          f"({warm[0] / floor[0]:.2f}x the import floor)")
    print(f"new store (prepare_store)           best {new_store[0]:.3f} s, median "
          f"{new_store[1]:.3f} s ({new_store[0] / floor[0]:.3f}x the import floor; MLflow's "
          f"own creation and migration {migration:.2f} s)")

    # the warm run reused every stage, never imported MLflow's SQLAlchemy store, and added
    # under 50 KiB to the store
    before = stored_bytes(tmp_path / "mlflow.db", tmp_path / "art")
    proc = subprocess.run([py, "-X", "importtime", *detect[1:]], cwd=tmp_path, env=env,
                          check=True, capture_output=True, text=True, timeout=300)
    after = stored_bytes(tmp_path / "mlflow.db", tmp_path / "art")
    added, added_blocks = after[0] - before[0], after[1] - before[1]
    print(f"a warm detect adds {added / 1024:.1f} KiB to the store ({added_blocks / 1024:.0f} "
          "KiB of blocks with its folders' own)")
    assert added < 50 * 1024, f"a warm detect added {added / 1024:.1f} KiB"
    summary = json.loads(Path(proc.stdout.split("summary ")[-1].split()[0]).read_text())
    assert summary["stages"] and all(s["reused"] for s in summary["stages"].values())
    assert "mlflow.store.tracking.sqlalchemy_store" not in proc.stderr

    # docs/benchmarks.md: against the import floor measured in the same run, the plugin
    # listing within 0.8x, a warm detect whose stage results are all reused within 1.4x, a
    # new store within 0.35x (1 s on a machine with a 2.9 s floor); absolutes printed only
    assert listing[0] <= 0.8 * floor[0], (
        f"+stage=plugins {listing[0]:.2f} s > 0.8x the floor {floor[0]:.2f} s")
    assert warm[0] <= 1.4 * floor[0], (
        f"warm detect {warm[0]:.2f} s > 1.4x the floor {floor[0]:.2f} s")
    assert new_store[0] <= 0.35 * floor[0], (
        f"new store {new_store[0]:.3f} s > 0.35x the floor {floor[0]:.2f} s")


JUDGE = """
import sys, time
from robodiag.guard import judge, parse_argv
jobs = int(sys.argv[1])
single = ["+robot=delta_drv90l", "+stage=detect", "tracking=none", "acquire.seed=100"]
sweep = ["-m", *single[:-1], "acquire.seed=" + ",".join(str(100 + n) for n in range(jobs))]
judge(parse_argv(single))  # imports, the registry, the plugins' own first checks

def best(argv, repeat):
    times = []
    for _ in range(repeat):
        start = time.process_time()
        judged = judge(parse_argv(argv))
        times.append(time.process_time() - start)
    return min(times), judged

one, _ = best(single, 3)
many, judged = best(sweep, 2)
assert len(judged.jobs) == jobs
print(one, many)
"""


@pytest.mark.benchmark
def test_sweep_judging_figures(tmp_path):
    """Judging a 24-job value sweep against judging one run of the same command, in one
    process (CPU seconds, best of a few): the jobs share their composition and checks."""
    jobs = 24
    print(f"\n{load()} (before)")
    proc = subprocess.run([sys.executable, "-c", JUDGE, str(jobs)], cwd=tmp_path,
                          env=_env(tmp_path / "cache"), check=True, capture_output=True,
                          text=True, timeout=600)
    one, many = (float(x) for x in proc.stdout.split())
    print(f"{load()} (after)")
    print(f"judging +robot=delta_drv90l +stage=detect tracking=none: one run {one:.2f} CPU-s, "
          f"a {jobs}-job acquire.seed sweep {many:.2f} CPU-s ({many / jobs:.3f} s a job, "
          f"{many / one:.2f}x one run)")
    # docs/scaleout.md: a job costs a fraction of a run to judge (its own config, copied from
    # the shared composition, and the checks of the settings it changes)
    assert many <= 8 * one, f"judging {jobs} jobs took {many / one:.2f}x judging one run"
