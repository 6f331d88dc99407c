"""Where the suite's CPU time goes: ``python -m pytest -p tests.cpu_per_test`` (from
``tests/``'s parent) prints, at the end, the CPU time
(user + system) of the tests, of the commands they started and waited for, and of the files
that cost most. Works with the xdist workers (each test's figures travel with its report)."""

from __future__ import annotations

import resource
import time
from collections import defaultdict

import pytest

_STARTED = pytest.StashKey[tuple[float, float]]()
_TOTALS: dict[str, list[float]] = defaultdict(lambda: [0.0, 0.0])


def _children() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item: pytest.Item) -> None:
    item.stash[_STARTED] = (time.process_time(), _children())


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    outcome = yield
    if call.when == "teardown" and _STARTED in item.stash:
        own, children = item.stash[_STARTED]
        outcome.get_result().user_properties.append(
            ("cpu", (time.process_time() - own, _children() - children)))


def pytest_runtest_logreport(report: pytest.TestReport) -> None:
    for key, value in report.user_properties:
        if key == "cpu":
            totals = _TOTALS[report.nodeid.split("::")[0]]
            totals[0] += value[0]
            totals[1] += value[1]


def pytest_terminal_summary(terminalreporter, exitstatus: int, config: pytest.Config) -> None:
    own = sum(t[0] for t in _TOTALS.values())
    children = sum(t[1] for t in _TOTALS.values())
    write = terminalreporter.write_line
    write(f"CPU time of the tests: {own:.0f} s in their processes, {children:.0f} s in the "
          "commands they started")
    ranked = sorted(_TOTALS.items(), key=lambda item: -sum(item[1]))
    for path, (mine, theirs) in ranked[:10]:
        write(f"  {mine + theirs:6.1f} s  {path}  ({theirs:.1f} s in commands)")
