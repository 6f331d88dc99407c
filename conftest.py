"""Session set-up shared by tests/ and examples/plugin_template/tests/."""

from __future__ import annotations

from pathlib import Path

import pytest

#: The separately packaged example plugin, installed into the test venv for the whole session.
PLUGIN_TEMPLATE = Path(__file__).resolve().parent / "examples" / "plugin_template"
PLUGIN_TEMPLATE_DIST = "robodiag-plugin-template"


def pytest_configure(config: pytest.Config) -> None:
    """Install examples/plugin_template (``pip install --no-deps -e``) once, before collection:
    the suite exercises it as any user would, through its entry point and its config dir."""
    import importlib.metadata
    import subprocess
    import sys

    try:
        dist = importlib.metadata.distribution(PLUGIN_TEMPLATE_DIST)
        installed = str(PLUGIN_TEMPLATE.as_uri()) in (dist.read_text("direct_url.json") or "")
    except importlib.metadata.PackageNotFoundError:
        installed = False
    if not installed:
        subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "--quiet", "-e",
                        str(PLUGIN_TEMPLATE)], check=True, capture_output=True)
    if str(PLUGIN_TEMPLATE) not in sys.path:  # this process started before the install
        sys.path.append(str(PLUGIN_TEMPLATE))
