"""The suite installs nothing into the environment that runs it: the example plugin is seen
by path (conftest.py), from this checkout, and a pytest run leaves site-packages as it was
(no entry added, removed or rewritten at its top, no file added or removed in any folder below:
a folder's modification time changes with its list of entries). Every run also checks itself:
conftest.py lists the environment's robodiag entries before and after and fails the run if they
differ."""

from __future__ import annotations

import importlib.metadata
import importlib.util
import os
import site
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path
from types import SimpleNamespace

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_the_template_plugin_comes_from_this_checkout_by_path():
    dist = importlib.metadata.distribution("robodiag-plugin-template")
    where = Path(str(dist.locate_file(""))).resolve()
    assert where.is_relative_to(Path(tempfile.gettempdir()).resolve()), where
    (entry,) = [ep for ep in dist.entry_points if ep.group == "robodiag.plugins"]
    import robodiag_template

    assert Path(robodiag_template.__file__).resolve().is_relative_to(ROOT / "examples")
    assert entry.value == "robodiag_template.plugin"


def site_listing() -> dict[str, float]:
    """Every top entry of the environment's site-packages and scripts folder, and every folder
    below site-packages, with its modification time."""
    paths = sysconfig.get_paths()
    dirs = {paths["purelib"], paths["platlib"], *site.getsitepackages()}
    listing = {str(p): p.stat().st_mtime for d in {*dirs, paths["scripts"]} if Path(d).is_dir()
               for p in Path(d).iterdir()}
    for top in dirs:
        for folder, _, _ in os.walk(top):
            listing[folder] = os.stat(folder).st_mtime
    return listing


def test_a_pytest_run_changes_nothing_in_site_packages(tmp_path):
    before = site_listing()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(ROOT / "plugins")])
    done = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-n0",
                           str(ROOT / "examples" / "plugin_template" / "tests"),
                           "-k", "components_fulfil"], cwd=ROOT, env=env,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert "1 passed" in done.stdout
    assert site_listing() == before


def root_conftest():
    """The repository's conftest.py, loaded under a name of its own (pytest holds it as
    ``conftest``, a name the tests' own conftest.py shares)."""
    spec = importlib.util.spec_from_file_location("robodiag_root_conftest", ROOT / "conftest.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_entries_listing_sees_what_an_install_changes(tmp_path):
    entries = root_conftest().environment_entries
    info = tmp_path / "robodiag-0.1.0.dist-info"
    info.mkdir()
    (info / "RECORD").write_text("robodiag/__init__.py\n")
    (tmp_path / "numpy").mkdir()
    before = entries([tmp_path])
    assert set(before) == {str(info), str(info / "RECORD")}
    (tmp_path / "numpy" / "new.py").write_text("")  # not robodiag's: not watched
    assert entries([tmp_path]) == before
    (info / "RECORD").write_text("robodiag/__init__.py\nrobodiag/x.py\n")
    assert entries([tmp_path]) != before
    before = entries([tmp_path])
    (tmp_path / "__editable__.robodiag_plugin_template-0.1.pth").write_text("/src\n")
    assert set(entries([tmp_path])) - set(before) == {
        str(tmp_path / "__editable__.robodiag_plugin_template-0.1.pth")}
    before = entries([tmp_path])
    (tmp_path / "robodiag.egg-link").symlink_to(tmp_path / "nowhere")  # a link to nothing
    assert set(entries([tmp_path])) - set(before) == {str(tmp_path / "robodiag.egg-link")}


@pytest.mark.parametrize("install", [False, True], ids=["untouched", "installed into"])
def test_a_run_that_changes_the_environment_fails(tmp_path, monkeypatch, capsys, install):
    module = root_conftest()
    monkeypatch.setattr(module, "environment_folders", lambda: {tmp_path})
    (tmp_path / "robodiag.pth").write_text("/work\n")
    config = SimpleNamespace(stash={module._ENTRIES: module.environment_entries()},
                             pluginmanager=SimpleNamespace(get_plugin=lambda name: None))
    session = SimpleNamespace(config=config, exitstatus=pytest.ExitCode.OK)
    if install:
        (tmp_path / "robodiag_template-0.1.0.dist-info").mkdir()
    module.pytest_sessionfinish(session)
    err = capsys.readouterr().err
    if install:
        assert session.exitstatus == pytest.ExitCode.TESTS_FAILED
        assert "changed the environment" in err and "robodiag_template-0.1.0.dist-info" in err
    else:
        assert session.exitstatus == pytest.ExitCode.OK and not err
