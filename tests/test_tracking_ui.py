"""MLflow's runs table, opened from the link robodiag prints, shows each run's verdict and
diagnosis as columns: ``mlflow ui`` on a free port, the page rendered in headless Chromium and
its grid read cell by cell.

Slow, and it needs a browser (``apt-get install -y chromium``):
``python -m pytest -m slow tests/test_tracking_ui.py -s``.
"""

from __future__ import annotations

import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest
import toy_plugins  # noqa: F401  (registers the toy plugins)
from mlflow_server_support import free_port, mlflow_process

import robodiag
from robodiag.registry import stage

CONF = str(Path(__file__).resolve().parent / "conf")
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
VOID = {"area", "base", "br", "col", "embed", "hr", "img", "input", "link", "meta", "source",
        "track", "wbr"}


@stage("toy_ui.diagnose", needs={"doubled": "numbers"}, config=("ext",), cache=False)
def diagnose(inputs, cfg, ctx):
    """Names a fault class after the size of the numbers (test stage)."""
    return {"summary": {"diagnosis": f"toy_fault_{int(inputs['doubled']['n'])}"}}


class RunsGrid(HTMLParser):
    """The rendered runs table: the column headers (``col-id`` to text) and, per run id (the
    grid row's ``row-id``), the text of each cell by column, over the pinned and the
    scrolling parts of the grid."""

    def __init__(self) -> None:
        super().__init__()
        self.headers: dict[str, str] = {}
        self.rows: dict[str, dict[str, str]] = {}
        self._open: list[tuple[str, str, str] | None] = []  # (kind, row id, column) per tag
        self._target: tuple[str, str, str] | None = None

    def handle_starttag(self, tag, attrs):
        if tag in VOID:
            return
        a = dict(attrs)
        role, col = a.get("role"), a.get("col-id")
        row = next((o[1] for o in reversed(self._open) if o and o[0] == "row"), None)
        mark = None
        if role == "row" and a.get("row-id"):
            mark = ("row", a["row-id"], "")
        elif role == "gridcell" and col and row:
            mark = ("cell", row, col)
            self.rows.setdefault(row, {})[col] = ""
        elif role == "columnheader" and col:
            mark = ("header", "", col)
            self.headers[col] = ""
        self._open.append(mark)
        if mark and mark[0] != "row":
            self._target = mark

    def handle_endtag(self, tag):
        if tag in VOID or not self._open:
            return
        if self._open.pop() == self._target:
            self._target = None

    def handle_data(self, data):
        if self._target is None or not data.strip():
            return
        kind, row, col = self._target
        if kind == "cell":
            self.rows[row][col] = (self.rows[row][col] + " " + data.strip()).strip()
        else:
            self.headers[col] = (self.headers[col] + " " + data.strip()).strip()


@pytest.mark.slow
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
    grid = RunsGrid()
    grid.feed(dom)
    assert grid.headers.get("tags.`verdict`") == "verdict", grid.headers
    assert grid.headers.get("tags.`diagnosis`") == "diagnosis", grid.headers
    expected = {summaries[0]["run_ids"]["parent"]: ("ext.toy.n=3", "OK", "-"),
                summaries[1]["run_ids"]["parent"]: ("ext.toy.n=8", "FAULT", "toy_fault_8")}
    for run_id, (asked, verdict, diagnosis) in expected.items():
        cells = grid.rows.get(run_id)
        assert cells is not None, f"run {run_id} is not a row of the table: {list(grid.rows)}"
        assert asked in cells.get("attributes.`Run Name`", ""), cells
        assert (cells.get("tags.`verdict`"), cells.get("tags.`diagnosis`")) == (
            verdict, diagnosis), cells
