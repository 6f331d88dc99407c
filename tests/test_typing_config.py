"""What `python -m mypy` checks (``[tool.mypy]`` in pyproject.toml): the core and every plugin
directory, so that a new module is checked from its first commit, minus an exclude list that
names existing modules only (an entry left behind by a renamed or removed module would hide
nothing and mislead the reader)."""

from __future__ import annotations

import re

from test_packaging import ROOT, pyproject


def _modules() -> list[str]:
    found = [*ROOT.glob("robodiag/**/*.py"), *ROOT.glob("plugins/**/*.py")]
    return sorted(p.relative_to(ROOT).as_posix() for p in found)


def test_mypy_checks_the_core_and_every_plugin_directory():
    mypy = pyproject()["tool"]["mypy"]
    assert sorted(mypy["files"]) == ["plugins", "robodiag"]
    assert all((ROOT / d).is_dir() for d in mypy["files"])


def test_every_excluded_pattern_names_one_existing_module():
    patterns = pyproject()["tool"]["mypy"].get("exclude", [])
    modules = _modules()
    for pattern in patterns:
        hits = [m for m in modules if re.search(pattern, m)]
        assert len(hits) == 1, f"exclude {pattern!r} matches {hits or 'no module'}"


def test_the_core_is_never_excluded():
    patterns = pyproject()["tool"]["mypy"].get("exclude", [])
    core = [m for m in _modules() if m.startswith("robodiag/")]
    assert core and not [m for m in core if any(re.search(p, m) for p in patterns)]

