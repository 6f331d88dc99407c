"""What `python -m mypy` checks (``[tool.mypy]`` in pyproject.toml): the core and every plugin
directory, whole, so that a new module is checked from its first commit."""

from __future__ import annotations

from test_packaging import ROOT, pyproject


def test_mypy_checks_the_core_and_every_plugin_directory():
    mypy = pyproject()["tool"]["mypy"]
    assert sorted(mypy["files"]) == ["plugins", "robodiag"]
    assert all((ROOT / d).is_dir() for d in mypy["files"])


def test_no_module_is_left_out_of_the_type_check():
    mypy = pyproject()["tool"]["mypy"]
    assert not mypy.get("exclude"), f"modules left out of mypy: {mypy['exclude']}"
    assert not any("ignore_errors" in section for section in pyproject()["tool"].get(
        "mypy", {}).get("overrides", []))
