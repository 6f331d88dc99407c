"""`python -m robodiag --help` lists every group's settings from its dataclass."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from robodiag.settings_help import group_help, setting_rows, settings_groups
from robodiag.usage import WIDTH, settings_text

ROOT = Path(__file__).resolve().parents[1]


@dataclass
class _Probe:
    """Probe settings: a group defined here only.

    Attributes:
        documented: meaning taken from the docstring.
    """

    counted: int = 7  # meaning taken from the field comment
    # meaning taken from the block above
    shared: list[str] | None = None
    documented: float = 0.5


def test_each_key_shows_type_default_and_meaning() -> None:
    lines = group_help("probe", _Probe)
    assert lines[0] == "probe: Probe settings: a group defined here only."
    text = "\n".join(lines)
    assert "probe.counted     int = 7  meaning taken from the field comment" in text
    assert "probe.shared      list[str] | null = null  meaning taken from the block above" in text
    assert "probe.documented  float = 0.5  meaning taken from the docstring." in text


def test_every_settings_group_and_key_is_printed() -> None:
    groups = settings_groups()
    assert {"acquire", "spc", "tracking", "train", "health", "fpde", "schedule"} <= set(groups)
    text = settings_text()
    for name, schema in groups.items():
        assert f"\n{name}:" in f"\n{text}", name
        for key, kind, default, _note in setting_rows(schema, name):
            assert f"  {key} " in text and f"{kind} = {default}"[:60] in text, key
    assert "  acquire.evaluation.original" in text  # nested settings, flattened
    assert all(len(line) <= WIDTH for line in text.splitlines())


def test_help_prints_the_settings_with_their_defaults(robodiag_cli) -> None:
    proc = robodiag_cli("--help")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "spc.center_ewma" in out and "float | null = null" in out
    assert "acquire.cycles" in out and "int = 4  cycles simulated under fault" in out
    assert "tracking.backend" in out and "str = 'sqlite'  sqlite | server | none" in out
