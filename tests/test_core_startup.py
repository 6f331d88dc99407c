"""Start-up stays light: loading every plugin imports no heavy library."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("mlflow", "sklearn", "mujoco", "pinocchio", "skfuzzy", "matplotlib", "scipy", "pandas")


def test_loading_all_plugins_imports_no_heavy_library():
    code = (
        "import sys, robodiag.app, robodiag.registry as r; r.load_plugins(); r.describe();"
        f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=60).stdout.strip()
    assert out == "", f"imported at start-up: {out}"


def test_every_first_party_plugin_is_found_through_entry_points():
    from importlib.metadata import entry_points

    names = {ep.name for ep in entry_points(group="robodiag.plugins")}
    assert {"core", "sim", "fpde", "spc", "health"} <= names
