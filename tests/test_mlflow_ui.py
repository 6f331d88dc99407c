"""The MLflow UI at the printed link shows the runs table with runs one can tell apart.

Slow, and it needs a browser: ``apt-get install chromium``; then
``python -m pytest -m slow tests/test_mlflow_ui.py -s``. It runs the README's three-fault
sweep twice (the second reuses every stage), starts ``mlflow ui`` on the project store, opens
the ``ui_runs`` link of a summary in headless Chromium and reads the rendered page.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mlflow_server_support import mlflow_process

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
FAULTS = ("none", "friction_j5", "belt_looseness_j5")


def _sweep(cwd: Path) -> list[dict]:
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    sweep_dir = cwd / "outputs" / "multirun" / f"s{time.time_ns()}"
    proc = subprocess.run(
        [sys.executable, "-m", "robodiag", "-m", "hydra/launcher=joblib",
         "+robot=delta_drv90l", "+stage=detect", f"fault={','.join(FAULTS)}",
         f"hydra.sweep.dir={sweep_dir}", "quiet=true"],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=1200)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return [json.loads(p.read_text()) for p in sorted(sweep_dir.glob("*/summary.json"))]


@pytest.mark.slow
@pytest.mark.skipif(CHROMIUM is None, reason="needs Chromium (apt-get install chromium)")
def test_the_printed_link_opens_the_runs_table(tmp_path):
    first = _sweep(tmp_path)
    second = _sweep(tmp_path)
    assert len(first) == len(second) == 3
    # the second sweep reuses every cached stage (diagnose, a follow-up, always runs)
    assert all(s["stages"][name]["reused"] for s in second for name in
               ("acquire", "baseline", "detect"))

    from mlflow.tracking import MlflowClient

    uri = f"sqlite:///{tmp_path / 'outputs' / 'mlflow.db'}"
    client = MlflowClient(tracking_uri=uri)
    names = set()
    for summary in first + second:
        parent = client.get_run(summary["run_ids"]["parent"])
        names.add(parent.info.run_name)
        assert parent.data.metrics, "the parent run logs the headline figures"
        detect = client.get_run(summary["run_ids"]["detect"])
        assert detect.data.metrics, f"detect run {detect.info.run_id} has no metrics"
        assert "fault_detected" in detect.data.metrics
    assert names == {f"detect · {fault} · delta_drv90l" for fault in FAULTS}, names

    with mlflow_process("ui", "--backend-store-uri", uri, cwd=str(tmp_path)) as (_, port):
        time.sleep(2)
        link = second[0]["ui_runs"].replace("127.0.0.1:5000", f"127.0.0.1:{port}")
        assert "workflowType=machine_learning" in link
        shot = tmp_path / "runs_table.png"
        flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync",
                 f"--user-data-dir={tmp_path / 'chrome'}", "--virtual-time-budget=30000",
                 "--window-size=1600,1000"]
        dom = subprocess.run([CHROMIUM, *flags, "--dump-dom", link], capture_output=True,
                             text=True, timeout=180).stdout
        subprocess.run([CHROMIUM, *flags, f"--screenshot={shot}", link], capture_output=True,
                       timeout=180)
    print(f"screenshot of the runs table: {shot}")
    assert "Send your first trace" not in dom  # not the GenAI view
    for fault in FAULTS:
        assert f"detect · {fault} · delta_drv90l" in dom, f"run of {fault} not in the table"
