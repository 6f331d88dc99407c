"""Benchmarks of the ml plugin: feature extraction speed and diagnose wall time.

Each against a reference measured in the same run: feature extraction against reading the
same operations' arrays from memory once, a diagnose whose model exists against the CLI's own
start-up (``+stage=compare``). The ratios are asserted; the times are printed.

python -m pytest tests/bench_ml.py -m benchmark -s
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.benchmark

#: Feature extraction may take at most this many times one read of the operations' arrays.
FEATURES_READ_RATIO = 25.0
#: A diagnose whose model exists may take at most this many times the CLI's start-up (it
#: imports scikit-learn and skops, reads the model and simulates 3 operations on top).
DIAGNOSE_STARTUP_RATIO = 2.0


def twin_shaped_operations(n: int):
    """`n` operations shaped like the twin's joint-5 diagnostic operations (267 x 31 channels)."""
    from robodiag.recording import ChannelSpec, Recording, make_labels

    kinds = ["q_cmd", "qd_cmd", "q_fb", "qd_fb", "tau_fb"]
    specs = [ChannelSpec(f"{k}_{j}", k, j) for k in kinds for j in range(1, 7)]
    specs.append(ChannelSpec("acc_z", "acc", None, axis="z"))
    rng = np.random.default_rng(0)
    labels = make_labels(n)
    labels["condition"] = np.array(["normal", "friction_j5", "belt_looseness_j5"] * n)[:n]
    return Recording(rng.normal(size=(n, 267, len(specs))), tuple(specs), 0.006, labels)


def test_feature_extraction_operations_per_second() -> None:
    from robodiag_ml.features import SignalFeatures

    rec = twin_shaped_operations(360)
    y = np.asarray(rec.labels["condition"])
    fx = SignalFeatures(stats_channels=["q_err_5", "tau_fb_5"], stats=["mean", "var"],
                        fft_channels=["tau_fb_5", "q_err_5", "acc_z"], fft_hz=[38.0, 68.0],
                        auto_lines=1, auto_band_hz=[20.0, 80.0], sample_time=0.006).fit(rec, y)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(1):  # one core: no BLAS threads
        best = min(_timed(lambda: fx.transform(rec)) for _ in range(15))
        read = min(_timed(lambda: rec.data.sum()) for _ in range(15))
    rate = rec.n_cycles / best
    print(f"\nfeature extraction (conf/features/drv90l_joint5.yaml, 13 features, 267-sample "
          f"operations): {rate:,.0f} operations/s on one core (best of 15 x 360 operations, "
          f"{best * 1000:.1f} ms); one read of the operations' arrays {read * 1000:.1f} ms "
          f"({best / read:.1f}x)")
    assert best <= FEATURES_READ_RATIO * read, f"{best / read:.1f}x one read of the arrays"


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def _cli(args: list[str], tmp: Path, name: str) -> tuple[float, dict]:
    env = {**os.environ, "PYTHONWARNINGS": "ignore", "OMP_NUM_THREADS": "1"}
    run_dir = tmp / name
    cmd = [sys.executable, "-m", "robodiag", *args, f"hydra.run.dir={run_dir}", "quiet=true",
           f"tracking.path={tmp / 'mlflow.db'}", f"tracking.artifacts={tmp / 'mlartifacts'}"]
    start = time.perf_counter()
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    took = time.perf_counter() - start
    assert done.returncode == 0, done.stderr[-2000:]
    summary = run_dir / "summary.json"
    return took, json.loads(summary.read_text()) if summary.is_file() else {}


#: What the CLI has loaded when the diagnose stage starts, then the model libraries.
IMPORT_FLOOR = ("import time, hydra, omegaconf, numpy, pandas, mlflow, mlflow.tracking\n"
                "start = time.perf_counter()\n"
                "from robodiag.models import skops_io\n"
                "skops_io()\n"
                "print(time.perf_counter() - start)")


def _model_libraries_import() -> float:
    """Seconds to import scikit-learn and skops (as robodiag does) after what the CLI loads."""
    done = subprocess.run([sys.executable, "-c", IMPORT_FLOOR], capture_output=True,
                          text=True, env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert done.returncode == 0, done.stderr[-2000:]
    return float(done.stdout.split()[-1])


def test_diagnose_wall_time_after_the_model_exists(tmp_path: Path) -> None:
    robot = ["+robot=delta_drv90l", "fleet=small"]
    _cli([*robot, "+stage=train"], tmp_path, "setup")  # simulate, train, register once
    # CLI start-up: compose, validate, open the store, query it, write summary.json; the two
    # commands alternate so that both see the same load of the shared machine
    # (shown, not judged: the start-up of the same command composing the robot's config too)
    startups, robot_startups, runs, imports = [], [], [], []
    for k in range(3):
        startups.append(_cli(["+stage=compare", "compare.robot=none"], tmp_path, f"c{k}")[0])
        robot_startups.append(_cli([*robot, "+stage=compare"], tmp_path, f"r{k}")[0])
        runs.append(_cli([*robot, "+stage=diagnose", "fault=belt_looseness_j5"], tmp_path,
                         f"d{k}"))
        imports.append(_model_libraries_import())
    startup = min(startups)
    assert all(summary["diagnosis"] == "belt_looseness_j5" for _, summary in runs)
    wall, summary = min(runs, key=lambda run: run[0])
    stages = {k: v["seconds"] for k, v in summary["stages"].items()}  # of the fastest run
    beyond = wall - startup
    print(f"\ndiagnose after the model exists: {wall:.2f} s wall (best of 3), CLI start-up "
          f"{startup:.2f} s (+stage=compare, best of 3): {beyond:.2f} s beyond start-up "
          f"({wall - min(robot_startups):.2f} s beyond {min(robot_startups):.2f} s for "
          f"{robot[0]} +stage=compare); "
          f"stages of that run {stages}; importing scikit-learn and skops after what the CLI "
          f"has loaded: {min(imports):.2f} s (best of 3); load average "
          f"{os.getloadavg()[0]:.1f}; {wall / startup:.2f}x the start-up")
    assert wall <= DIAGNOSE_STARTUP_RATIO * startup, f"{wall / startup:.2f}x the start-up"
