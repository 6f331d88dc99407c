"""The fleet page rendered in headless Chromium: units, states and the worst unit visible."""

from __future__ import annotations

import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import pytest
from fleet_support import FakeStore, detect, diagnose, health
from robodiag_fleet import grading, page
from robodiag_fleet.records import sessions


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("no Chromium on this machine (apt-get install -y chromium)")


def rendered_dom(html_file: Path) -> str:
    """The DOM Chromium builds from the file (no server: a file:// URL)."""
    done = subprocess.run(
        [chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
         "--user-data-dir=" + str(html_file.parent / "chromium-profile"),
         "--dump-dom", html_file.as_uri()],
        capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


class Rows(HTMLParser):
    """The fleet table's rows as (unit, state, cell texts), and the worst-unit line."""

    def __init__(self) -> None:
        super().__init__()
        self.rows: list[tuple[str, str, list[str]]] = []
        self.worst = ""
        self._cells: list[str] | None = None
        self._in_worst = False
        self._svg = 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "tr" and "data-unit" in a:
            self.rows.append((a["data-unit"], a["data-state"], []))
            self._cells = self.rows[-1][2]
        elif tag == "td" and self._cells is not None:
            self._cells.append("")
        elif tag == "p" and a.get("id") == "worst":
            self._in_worst = True
        elif tag == "svg":
            self._svg += 1

    def handle_endtag(self, tag):
        if tag == "tr":
            self._cells = None
        elif tag == "p":
            self._in_worst = False

    def handle_data(self, data):
        if self._cells:
            self._cells[-1] += data.strip()
        if self._in_worst:
            self.worst += data


def fleet_page(tmp_path: Path) -> tuple[Path, list[grading.UnitState]]:
    store = FakeStore()
    for unit in ("twin-01", "twin-02", "twin-03"):
        store.session(unit, detect(False), health(0.89, "good"))
    store.session("twin-04", detect(True, 2), diagnose("friction_j2", 2))
    store.session("twin-05", detect(False), health(0.61, "slight_aging", weakest=5))
    units = sessions(store.parents(), store.stages(), store.summary)
    states = grading.rank(units, ["good"])
    path = tmp_path / "fleet.html"
    path.write_text(page.render("delta_drv90l", states, units, 20, "at noon"))
    return path, states


def test_chromium_shows_units_states_and_the_worst_unit(tmp_path):
    path, states = fleet_page(tmp_path)
    dom = rendered_dom(path)
    parsed = Rows()
    parsed.feed(dom)
    assert [(u, s) for u, s, _ in parsed.rows] == [(s.unit, s.state) for s in states]
    assert parsed.rows[0][:2] == ("twin-04", "FAULT")
    assert parsed.rows[1][:2] == ("twin-05", "WARN")
    cells = {u: c for u, _, c in parsed.rows}
    assert cells["twin-04"][1] == "FAULT" and cells["twin-04"][4] == "2"
    assert cells["twin-04"][5] == "friction_j2"
    assert cells["twin-01"][1] == "OK" and cells["twin-01"][2] == "0.890"
    assert re.search(r"Needs attention first:\s*twin-04 \(FAULT, joint 2, friction_j2\)",
                     parsed.worst)
    assert parsed._svg == len(states)  # one inline chart per unit, nothing fetched


def test_the_page_is_one_file_with_nothing_to_fetch(tmp_path):
    path, _ = fleet_page(tmp_path)
    html = path.read_text()
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:|//|file:)""", html)
    assert "<script" not in html
