"""The suite installs nothing into the environment that runs it: the example plugin is seen
by path (conftest.py), from this checkout, and a pytest run leaves site-packages as it was
(no entry added, removed or rewritten at its top, no file added or removed in any folder below:
a folder's modification time changes with its list of entries)."""

from __future__ import annotations

import importlib.metadata
import os
import site
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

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
