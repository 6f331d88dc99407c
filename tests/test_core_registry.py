"""The plugin contract: kinds with protocols, check_component, broken plugins."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from robodiag import registry
from robodiag.registry import ContractError, check_component, component


def test_every_registered_component_fulfils_its_kind():
    registry.load_plugins()
    checked = 0
    for kind_name in registry.kinds():
        for name in registry.names(kind_name):
            check_component(kind_name, registry.get(kind_name, name).obj)
            checked += 1
    assert checked >= 30  # the first-party plugins alone register more than this
    assert registry.broken() == {}


def test_every_kind_has_a_protocol_and_a_description():
    for name, definition in registry.kinds().items():
        assert definition.description, name
        assert definition.protocol is not None, name


def test_component_missing_an_interface_method_is_refused_at_registration():
    registry.load_plugins()
    with pytest.raises(ContractError, match=r"rules 'NoFlags' lacks the method 'flags' of the "
                                            r"rules interface \(RuleSet\)"):
        @component("rules", "no_flags")
        class NoFlags:
            rule_numbers = range(1, 2)

            def counts(self, flags):
                return {}

            def alarm_thresholds(self):
                return {}

    assert "no_flags" not in registry.names("rules")


def test_component_whose_method_needs_more_arguments_is_refused():
    registry.load_plugins()

    class Rules:
        rule_numbers = range(1, 2)

        def flags(self, values, center, sigma, extra):
            return {}

        def counts(self, flags):
            return {}

        def alarm_thresholds(self):
            return {}

    with pytest.raises(ContractError, match="flags.*does not match the rules interface"):
        check_component("rules", Rules)
    del Rules.flags
    with pytest.raises(ContractError, match="lacks the method 'flags'"):
        check_component("rules", Rules)


def test_component_of_an_undeclared_kind_is_refused():
    registry.load_plugins()
    with pytest.raises(ContractError, match="unknown plugin kind 'nonsense'"):
        component("nonsense", "x")(type("X", (), {}))


def _fake_dist(root: Path, name: str, module: str, body: str) -> None:
    (root / f"{module}.py").write_text(body)
    info = root / f"{name}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[robodiag.plugins]\n{name} = {module}\n")


def test_broken_plugin_is_one_warning_and_listed_as_broken(tmp_path):
    _fake_dist(tmp_path, "brokenplug", "brokenplug_mod",
               "raise RuntimeError('this plugin is broken on purpose')\n")
    env = {**os.environ, "PYTHONPATH": str(tmp_path)}
    work = tmp_path / "work"  # the CLI never imports from its working directory
    work.mkdir()
    proc = subprocess.run([sys.executable, "-m", "robodiag", "+stage=plugins",
                           f"hydra.run.dir={tmp_path / 'run'}"],
                          cwd=work, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    # other plugins of the caller's environment may warn too: count only this one's lines
    warnings = [line for line in proc.stderr.splitlines()
                if "warning" in line and "brokenplug" in line]
    assert len(warnings) == 1, proc.stderr
    assert "plugin 'brokenplug' (brokenplug_mod) failed to load and is skipped" in warnings[0]
    assert "RuntimeError: this plugin is broken on purpose" in warnings[0]
    assert "BROKEN plugin brokenplug: RuntimeError" in proc.stdout
    assert "spc.detect" in proc.stdout  # every other plugin is still there
    # a run that needs the broken plugin fails with one line naming it, exit 2
    pipelines = tmp_path / "conf" / "pipeline"
    pipelines.mkdir(parents=True)
    (pipelines / "needs_broken.yaml").write_text(
        "name: needs_broken\nstages:\n  detect: brokenplug.detect\n")
    proc = subprocess.run([sys.executable, "-m", "robodiag", "--config-dir",
                           str(tmp_path / "conf"), "+robot=beagle2", "pipeline=needs_broken",
                           "+stage=detect", "tracking=none", f"hydra.run.dir={tmp_path / 'r2'}"],
                          cwd=work, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    error = proc.stderr.strip().splitlines()[-1]
    assert "unknown stage 'brokenplug.detect'" in error
    assert "plugins that failed to load: brokenplug: RuntimeError" in error
