"""MLflow's runs table, opened from the link robodiag prints, shows each run's verdict and
diagnosis as columns: ``mlflow ui`` on a free port, the page rendered in headless Chromium.

Slow, and it needs a browser (``apt-get install -y chromium``):
``python -m pytest -m slow tests/test_tracking_ui.py -s``.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest
import toy_plugins  # noqa: F401  (registers the toy plugins)
from mlflow_server_support import free_port, mlflow_process

import robodiag
from robodiag.registry import stage

CONF = str(Path(__file__).resolve().parent / "conf")
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


@stage("toy_ui.diagnose", needs={"doubled": "numbers"}, config=("ext",), cache=False)
def diagnose(inputs, cfg, ctx):
    """Names a fault class after the size of the numbers (test stage)."""
    return {"summary": {"diagnosis": f"toy_fault_{int(inputs['doubled']['n'])}"}}


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="MLflow 3.18's runs table renders the runs from the "
                   "printed link but not the verdict columns of the shared view it names")
@pytest.mark.skipif(CHROMIUM is None, reason="needs Chromium (apt-get install -y chromium)")
def test_the_runs_table_shows_verdict_and_diagnosis_columns(tmp_path):
    port = free_port()
    store = [f"tracking.path={tmp_path / 'mlflow.db'}",
             f"tracking.artifacts={tmp_path / 'art'}", f"tracking.ui_port={port}"]
    summaries = [robodiag.run(["--config-dir", CONF, "+robot=toy", "pipeline=toy_diagnose",
                               "+stage=detect", f"ext.toy.n={n}", "ext.toy.limit=30", *store,
                               f"hydra.run.dir={tmp_path / f'run{n}'}", "quiet=true"])
                 for n in (3, 8)]
    assert [s["fault_detected"] for s in summaries] == [False, True]
    link = summaries[-1]["ui_runs"]
    assert link.startswith(f"http://127.0.0.1:{port}/") and "workflowType=machine_learning" in link
    uri = f"sqlite:///{tmp_path / 'mlflow.db'}"
    with mlflow_process("ui", "--backend-store-uri", uri, "--workers", "1", port=port,
                        cwd=str(tmp_path)):
        flags = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", f"--user-data-dir={tmp_path / 'chrome'}",
                 "--virtual-time-budget=30000", "--window-size=1800,1000"]
        dom = subprocess.run([CHROMIUM, *flags, "--dump-dom", link], capture_output=True,
                             text=True, timeout=600).stdout
    (tmp_path / "runs_table.html").write_text(dom)
    assert "Send your first trace" not in dom  # the runs table, not the GenAI view
    assert "Error loading shared view state" not in dom
    assert "detect · toy" in dom, "no runs in the table"
    for column in ("verdict", "diagnosis"):
        assert f">{column}<" in dom, f"no {column} column in the runs table"
    assert ">FAULT<" in dom and ">OK<" in dom
    assert ">toy_fault_8<" in dom
