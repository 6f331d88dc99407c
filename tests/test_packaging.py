"""The distribution's layout: every data directory of a package is listed in pyproject.toml
(else the build warns "package would be ignored" and a later setuptools drops its files), and
the LICENSE the metadata names exists."""

from __future__ import annotations

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def pyproject() -> dict:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        from pip._vendor import tomli as tomllib
    return tomllib.loads((ROOT / "pyproject.toml").read_text())


def data_dirs(package: str, directory: Path) -> set[str]:
    """Dotted names of the subdirectories of `directory` that hold files but no module."""
    found = set()
    for sub in directory.rglob("*"):
        if not sub.is_dir() or sub.name == "__pycache__" or sub.name.startswith("."):
            continue
        files = [f for f in sub.iterdir() if f.is_file()]
        if files and not any(f.suffix == ".py" for f in files):
            found.add(".".join([package, *sub.relative_to(directory).parts]))
    return found


def test_every_data_directory_is_a_listed_package():
    setuptools = pyproject()["tool"]["setuptools"]
    listed = set(setuptools["packages"])
    mapped = {pkg: ROOT / d for pkg, d in setuptools["package-dir"].items()}
    mapped.setdefault("robodiag", ROOT / "robodiag")
    missing = set()
    for package, directory in mapped.items():
        assert package in listed, package
        missing |= data_dirs(package, directory) - listed
    assert not missing, f"add to [tool.setuptools] packages in pyproject.toml: {sorted(missing)}"


def test_license_metadata_is_an_spdx_expression_with_its_file():
    project = pyproject()["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]
    assert "MIT License" in (ROOT / "LICENSE").read_text()
    assert any(c.startswith("Programming Language :: Python :: 3") for c in project["classifiers"])
