"""Set-up shared by tests/ and examples/plugin_template/tests/.

The separately packaged example plugin (examples/plugin_template) is made visible to the test
process and its subprocesses by path, as an installed distribution would be: a temporary
``*.dist-info`` directory with its entry points, and its source directory, go first on
``sys.path`` and ``PYTHONPATH``. Nothing is installed into the environment running pytest, and
the temporary directory is removed at the end of the run. The run checks that it leaves the
environment as it found it: the robodiag entries of site-packages and of the scripts folder
(the installed distribution, its ``.pth`` and finder, the ``robodiag`` command) are listed with
their modification times, sizes and digests before and after, and a difference fails the run.

The default suite runs on every core (pytest-xdist, ``-n auto`` in pyproject.toml); the
benchmarks measure speed, so a run that selects them (``-m benchmark``) stays in one process.
Where Python is told not to write bytecode (``PYTHONDONTWRITEBYTECODE``), the run's processes
(workers and every command a test starts) share one bytecode cache in a temporary folder
(``PYTHONPYCACHEPREFIX``), removed at the end: nothing is written next to the sources, and no
module is compiled again by each of the hundreds of commands the suite runs. A run on several
workers gives each of them (and the commands they start) one BLAS thread: a worker per core
already keeps every core busy, and BLAS threads that wait for a busy core cost far more than
they gain (a batch of small SVDs took ten times as long). A process that runs tests is tuned
as the ``robodiag`` command tunes itself (robodiag.command_tuning): the suite composes
hundreds of configs in its own processes.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import site
import sys
import sysconfig
import tempfile
from collections.abc import Iterable
from pathlib import Path

import pytest

PLUGIN_TEMPLATE = Path(__file__).resolve().parent / "examples" / "plugin_template"
_added: list[str] = []


def environment_folders() -> set[Path]:
    """The environment's site-packages and scripts folders."""
    paths = sysconfig.get_paths()
    return {Path(d) for d in (paths["purelib"], paths["platlib"], paths["scripts"],
                              *site.getsitepackages()) if Path(d).is_dir()}


def environment_entries(folders: Iterable[Path] | None = None) -> dict[str, tuple]:
    """Each entry named like robodiag at the top of `folders` (the environment's, by default),
    and each file below such an entry, with its modification time, size and digest."""
    out: dict[str, tuple] = {}
    for folder in environment_folders() if folders is None else folders:
        for top in Path(folder).iterdir():
            if "robodiag" not in top.name.lower():
                continue
            for path in [top, *sorted(top.rglob("*"))] if top.is_dir() else [top]:
                info = path.lstat()  # a link as itself (it may point nowhere)
                digest = (hashlib.sha256(path.read_bytes()).hexdigest()
                          if path.is_file() and not path.is_symlink()
                          and info.st_size < 1 << 20 else "")
                out[str(path)] = (info.st_mtime_ns, info.st_size, digest)
    return out


def pytest_configure(config: pytest.Config) -> None:
    """Put the template plugin on the path (first, so that it is this checkout's copy), and
    note the environment's robodiag entries (in the process that runs the session)."""
    from robodiag.testing import plugin_on_path

    if not hasattr(config, "workerinput"):
        config.stash[_ENTRIES] = environment_entries()

    where = Path(tempfile.mkdtemp(prefix="robodiag-template-"))
    config.stash[_TEMP] = where
    paths = plugin_on_path(PLUGIN_TEMPLATE, where)
    sys.path[:0] = paths
    _added[:] = paths
    old = os.environ.get("PYTHONPATH")
    wanted = {"PYTHONPATH": os.pathsep.join([*paths, *([old] if old else [])]),
              **_shared_bytecode(where / "pycache")}
    if not hasattr(config, "workerinput") and (config.getoption("numprocesses", 0) or 0) > 1:
        wanted.update(_one_blas_thread())
    config.stash[_OLD_ENVIRONMENT] = _set_environment(wanted)
    if hasattr(config, "workerinput") or config.getoption("dist", "no") == "no":
        from robodiag.command_tuning import tune_for_command

        tune_for_command()  # the processes that run tests, not one that hands them out


def _set_environment(values: dict[str, str | None]) -> dict[str, str | None]:
    """Set (None: remove) these variables for the processes started from now on; the values
    they had, to set back."""
    old = {name: os.environ.get(name) for name in values}
    for name, value in values.items():
        if value is None:
            os.environ.pop(name, None)
        else:
            os.environ[name] = value
    return old


def _shared_bytecode(folder: Path) -> dict[str, str | None]:
    """One bytecode cache in `folder` for the run, where writing bytecode is turned off."""
    if not os.environ.get("PYTHONDONTWRITEBYTECODE") or os.environ.get("PYTHONPYCACHEPREFIX"):
        return {}
    return {"PYTHONDONTWRITEBYTECODE": None, "PYTHONPYCACHEPREFIX": str(folder)}


_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def _one_blas_thread() -> dict[str, str | None]:
    """One BLAS thread, where the caller chose no number."""
    if any(os.environ.get(name) for name in _THREAD_VARS):
        return {}
    return dict.fromkeys(_THREAD_VARS, "1")


@pytest.hookimpl(optionalhook=True)
def pytest_xdist_auto_num_workers(config: pytest.Config) -> int | None:
    """No workers for a run of the benchmarks (their ratios assume an otherwise idle run)."""
    selected = (config.option.markexpr or "").replace("not benchmark", "")
    return 0 if "benchmark" in selected else None


def pytest_sessionfinish(session: pytest.Session) -> None:
    """Fail the run if it changed a robodiag entry of the environment."""
    before = session.config.stash.get(_ENTRIES, None)
    if before is None:
        return
    after = environment_entries()
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
    if changed:
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        line = ("the test run changed the environment it ran in (a test must not install "
                "into it): " + ", ".join(changed[:5]))
        if reporter is not None:
            reporter.write_line(line, red=True)
        else:
            print(line, file=sys.stderr)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED


def pytest_unconfigure(config: pytest.Config) -> None:
    for path in _added:
        if path in sys.path:
            sys.path.remove(path)
    _set_environment(config.stash.get(_OLD_ENVIRONMENT, {}))
    temp = config.stash.get(_TEMP, None)
    if temp is not None:
        shutil.rmtree(temp, ignore_errors=True)


_TEMP = pytest.StashKey[Path]()
_ENTRIES = pytest.StashKey[dict]()
_OLD_ENVIRONMENT = pytest.StashKey[dict]()
