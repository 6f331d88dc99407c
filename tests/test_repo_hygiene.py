"""No file of the repository narrates its development: no sessions, issue numbers, dated
history, citations of documents outside the repository or old commits. The git log and
CHANGELOG.md carry the history."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

#: What narration looks like (case-insensitive).
PATTERNS = {
    "a work session": r"\bsession \d",
    "an issue number": r"\bissues? #?\d",
    "a design note outside the repository": r"\bDESIGN \xa7",
    "a dated history entry": r"\b20\d\d-[01]\d-[0-3]\d\b",
    "an old commit": r"\bcommit [0-9a-f]{7,40}\b",
    "a replaced twin": r"\bthe earlier twin\b",
}
NARRATION = re.compile("|".join(f"(?:{p})" for p in PATTERNS.values()), re.IGNORECASE)
#: Not text: data files and images.
SKIP_SUFFIXES = {".data", ".png", ".npz", ".npy", ".parquet", ".mcap", ".db"}


def tracked_files() -> list[Path]:
    """The repository's tracked files (git), or every file outside outputs/ and dot-dirs."""
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                             check=True).stdout.decode()
        names = [n for n in out.split("\0") if n]
    except (OSError, subprocess.CalledProcessError):
        names = [str(p.relative_to(ROOT)) for p in ROOT.rglob("*") if p.is_file()
                 and not any(part.startswith(".") or part == "outputs"
                             for part in p.relative_to(ROOT).parts)]
    return [ROOT / n for n in names if Path(n).suffix not in SKIP_SUFFIXES]


def narration(text: str) -> list[tuple[int, str]]:
    """(line number, line) of each line that narrates development."""
    return [(i, line.strip()) for i, line in enumerate(text.splitlines(), 1)
            if NARRATION.search(line)]


# (each sample split in two literals, so that this file does not match itself)
@pytest.mark.parametrize("line", [
    "Sess" "ion 5 (the same day) measured 1.9 s", "re-measured on the twin of iss" "ue 12",
    "the default before iss" "ue #10", "a design note (DES" "IGN \u00a76 item 4)",
    "In the run of 2026" "-12-18 it took 8 s", "the code before (com" "mit b130d57) took 7 s",
    "on the earlier" " twin they gave 0.911"])
def test_the_patterns_catch_narration(line):
    assert narration(line), line


@pytest.mark.parametrize("line", [
    "@pytest.fixture(scope=\"session\")", "rng = np.random.default_rng(2026)",
    "paper 001 \u00a73.2, Tables 4-6", "a session-wide tracking store",
    "outputs/runs/<time>/summary.json"])
def test_the_patterns_leave_plain_text_alone(line):
    assert not narration(line), line


def test_no_tracked_file_narrates_development():
    files = tracked_files()
    assert len(files) > 100 and ROOT / "README.md" in files
    hits = []
    for path in files:
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue
        hits += [f"{path.relative_to(ROOT)}:{n}: {line[:90]}" for n, line in narration(text)]
    assert not hits, "development narration (the git log and CHANGELOG.md carry history):\n" + (
        "\n".join(hits))
