"""Set-up shared by tests/ and examples/plugin_template/tests/.

The separately packaged example plugin (examples/plugin_template) is made visible to the test
process and its subprocesses by path, as an installed distribution would be: a temporary
``*.dist-info`` directory with its entry points, and its source directory, go first on
``sys.path`` and ``PYTHONPATH``. Nothing is installed into the environment running pytest, and
the temporary directory is removed at the end of the run.

The default suite runs on every core (pytest-xdist, ``-n auto`` in pyproject.toml); the
benchmarks measure speed, so a run that selects them (``-m benchmark``) stays in one process.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

PLUGIN_TEMPLATE = Path(__file__).resolve().parent / "examples" / "plugin_template"
_added: list[str] = []


def pytest_configure(config: pytest.Config) -> None:
    """Put the template plugin on the path (first, so that it is this checkout's copy)."""
    from robodiag.testing import plugin_on_path

    where = Path(tempfile.mkdtemp(prefix="robodiag-template-"))
    config.stash[_TEMP] = where
    paths = plugin_on_path(PLUGIN_TEMPLATE, where)
    sys.path[:0] = paths
    _added[:] = paths
    old = os.environ.get("PYTHONPATH")
    config.stash[_OLD_PYTHONPATH] = old
    os.environ["PYTHONPATH"] = os.pathsep.join([*paths, *([old] if old else [])])


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_auto_num_workers(config: pytest.Config) -> int | None:
    """No workers for a run of the benchmarks (their ratios assume an otherwise idle run)."""
    selected = (config.option.markexpr or "").replace("not benchmark", "")
    return 0 if "benchmark" in selected else None


def pytest_unconfigure(config: pytest.Config) -> None:
    for path in _added:
        if path in sys.path:
            sys.path.remove(path)
    old = config.stash.get(_OLD_PYTHONPATH, None)
    if old is None:
        os.environ.pop("PYTHONPATH", None)
    else:
        os.environ["PYTHONPATH"] = old
    temp = config.stash.get(_TEMP, None)
    if temp is not None:
        shutil.rmtree(temp, ignore_errors=True)


_TEMP = pytest.StashKey[Path]()
_OLD_PYTHONPATH = pytest.StashKey["str | None"]()
