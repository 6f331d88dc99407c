"""No test of the default suite asserts a wall time: a busy machine must not fail it.

Every ``assert`` of tests/test_*.py is read (its syntax tree): it may not call a clock
(``time.time``, ``perf_counter``, ``monotonic``, ``process_time`` and their ``_ns`` forms,
``timeit``) nor use a name that holds a clock's reading or a value computed from one. Clocks
stay allowed for deadlines of a wait (``while time.monotonic() < deadline``) and in the
benchmarks (tests/bench_*.py), which assert ratios measured in the same run. The check's own
examples are source files under tests/data/clock_asserts/ (``timed/`` must be reported,
``untimed/`` not), so that no test file holds a timed assert even as a string.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
CLOCKS = {"time", "time_ns", "perf_counter", "perf_counter_ns", "monotonic", "monotonic_ns",
          "process_time", "process_time_ns", "thread_time", "thread_time_ns", "timeit",
          "default_timer"}


def _clock_names(tree: ast.AST) -> set[str]:
    """The clocks' names, with those a ``from time import perf_counter as pc`` gives."""
    names = set(CLOCKS)
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module in ("time", "timeit"):
            names |= {a.asname for a in node.names if a.name in CLOCKS and a.asname}
    return names


_ARITHMETIC = {"abs", "round", "float", "int", "min", "max", "sum"}


def _timed(node: ast.AST, clocks: set[str], timed: set[str]) -> bool:
    """`node` is a clock's reading or arithmetic on one (not a value merely made with one,
    such as a run created with a past start time or a folder named after the time)."""
    if isinstance(node, ast.Name):
        return node.id in timed
    if isinstance(node, ast.Call):
        func = node.func
        name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
        return name in clocks or (name in _ARITHMETIC
                                  and any(_timed(a, clocks, timed) for a in node.args))
    if isinstance(node, ast.BinOp):
        return _timed(node.left, clocks, timed) or _timed(node.right, clocks, timed)
    if isinstance(node, ast.UnaryOp):
        return _timed(node.operand, clocks, timed)
    return False


def _bound(node: ast.AST) -> set[str]:
    """The plain names an assignment binds (``a``, ``a, b``; not ``d[key]`` nor ``x.y``)."""
    targets = getattr(node, "targets", None) or [getattr(node, "target", None)]
    out: set[str] = set()
    while targets:
        target = targets.pop()
        if isinstance(target, ast.Name):
            out.add(target.id)
        elif isinstance(target, (ast.Tuple, ast.List)):
            targets += target.elts
        elif isinstance(target, ast.Starred):
            targets.append(target.value)
    return out


_SCOPES = (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef)


def _in_scope(scope: ast.AST) -> list[ast.AST]:
    """The nodes of `scope`, without those of the functions and classes defined in it."""
    out, todo = [], list(ast.iter_child_nodes(scope))
    while todo:
        node = todo.pop()
        out.append(node)
        if not isinstance(node, _SCOPES):
            todo += ast.iter_child_nodes(node)
    return out


def timed_asserts(source: str) -> list[int]:
    """Line numbers of the asserts in `source` that read a clock, directly or through names
    assigned (in the same function) from a clock or from such names."""
    tree = ast.parse(source)
    clocks = _clock_names(tree)
    scopes = [tree, *(n for n in ast.walk(tree) if isinstance(n, _SCOPES))]
    lines: set[int] = set()
    for scope in scopes:
        nodes = _in_scope(scope)
        assigns = [n for n in nodes
                   if isinstance(n, (ast.Assign, ast.AugAssign, ast.AnnAssign, ast.NamedExpr))
                   and getattr(n, "value", None) is not None]
        timed: set[str] = set()
        grown = True
        while grown:  # a name computed from a timed name is timed too
            grown = False
            for node in assigns:
                if _timed(node.value, clocks, timed):
                    new = _bound(node) - timed
                    if new:
                        timed |= new
                        grown = True
        for node in nodes:
            if isinstance(node, ast.Assert) and any(_timed(sub, clocks, timed)
                                                    for sub in ast.walk(node.test)):
                lines.add(node.lineno)
    return sorted(lines)


PLANTED = TESTS / "data" / "clock_asserts"


def _planted(kind: str) -> list[Path]:
    return sorted((PLANTED / kind).glob("*.txt"))


def hits_in(files: list[Path]) -> list[str]:
    """``name:line`` of each timed assert in `files`."""
    return [f"{path.name}:{line}" for path in files
            for line in timed_asserts(path.read_text(encoding="utf-8"))]


def test_the_planted_examples_are_there():
    assert len(_planted("timed")) >= 4 and len(_planted("untimed")) >= 4


@pytest.mark.parametrize("path", _planted("timed"), ids=lambda p: p.stem)
def test_the_check_finds_a_timed_assert(path):
    source = path.read_text(encoding="utf-8")
    lines = timed_asserts(source)
    assert lines, source
    assert all(source.splitlines()[n - 1].lstrip().startswith("assert") for n in lines)


@pytest.mark.parametrize("path", _planted("untimed"), ids=lambda p: p.stem)
def test_the_check_leaves_deadlines_and_sample_times_alone(path):
    source = path.read_text(encoding="utf-8")
    assert not timed_asserts(source), source


def test_the_scan_reports_a_planted_file_by_name_and_line():
    timed = _planted("timed")
    hits = hits_in(timed + _planted("untimed"))
    assert {hit.split(":")[0] for hit in hits} == {path.name for path in timed}


def test_no_default_test_asserts_a_wall_time():
    files = sorted(TESTS.glob("test_*.py"))
    assert len(files) > 50
    hits = hits_in(files)
    assert not hits, "asserts on a clock (assert a ratio in a tests/bench_*.py instead): " + (
        ", ".join(hits))
