"""`+stage=plugins`: one line per entry within 100 columns; `plugins.verbose=true` adds each
entry's whole description and its parameters, still within 100 columns."""

from __future__ import annotations

import pytest

import robodiag


def listing(capsys: pytest.CaptureFixture[str], tmp_path, *extra: str) -> list[str]:
    robodiag.run(["+stage=plugins", "tracking=none", f"hydra.run.dir={tmp_path}", *extra])
    # the runner's own lines (the summary's path: as long as the temporary dir) are not the
    # listing's
    return [line for line in capsys.readouterr().out.splitlines()
            if not line.startswith("robodiag: ")]


def test_the_listing_fits_100_columns_one_line_per_entry(capsys, tmp_path):
    lines = listing(capsys, tmp_path / "short")
    assert lines and max(len(line) for line in lines) <= 100
    entries = [line for line in lines if line.startswith("  ") and not line.startswith("   ")]
    assert any(line.split()[0] == "spc.detect" and line.endswith("[spc]") for line in entries)
    nelson = next(line for line in entries if line.split()[0] == "nelson")
    assert "k2=" not in nelson  # parameters only in the detail view
    assert not any("<function" in line or "<class" in line for line in lines)


def test_the_verbose_view_adds_descriptions_and_parameters(capsys, tmp_path):
    short = listing(capsys, tmp_path / "short")
    lines = listing(capsys, tmp_path / "long", "plugins.verbose=true")
    assert max(len(line) for line in lines) <= 100 and len(lines) > len(short)
    at = lines.index("  nelson  [spc]")
    assert lines[at + 1].startswith("      Nelson rules")
    assert any(line.strip().startswith("- k2=9, k3=6") for line in lines[at + 1:at + 4])
    stage_at = next(i for i, line in enumerate(lines) if line.startswith("  spc.detect  "))
    assert any("needs " in line for line in lines[stage_at + 1:stage_at + 5])
