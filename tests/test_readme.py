"""The README for users: short, its quick start runs as written and prints what it shows, and
every figure of docs/results.md has the command that produces it next to it."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
RESULTS = ROOT / "docs" / "results.md"
FENCE = re.compile(r"```([^\n]*)\n(.*?)```", re.S)


def section(text: str, title: str) -> str:
    start = text.index(f"\n## {title}\n")
    end = text.find("\n## ", start + 4)
    return text[start:end if end > 0 else None]


def quick_start() -> list[tuple[list[str], str]]:
    """(commands of a ```bash block, the ```text block after it) of the quick start."""
    pairs: list[tuple[list[str], str]] = []
    for info, code in FENCE.findall(section(README.read_text(), "Quick start")):
        if info.strip() == "bash":
            pairs.append(([line for line in code.splitlines() if line.strip()], ""))
        elif info.strip() == "text" and pairs:
            pairs[-1] = (pairs[-1][0], code)
    return pairs


def normalised(text: str) -> list[str]:
    """Lines without what differs between runs: times, run dirs, run ids."""
    text = re.sub(r"done in \d+\.\d+ s", "done in <t> s", text)
    text = re.sub(r"\S*outputs/runs/\S+/summary\.json", "outputs/runs/<time>/summary.json", text)
    text = re.sub(r"\b[0-9a-f]{32}\b", "<run id>", text)
    text = re.sub(r"(?m)^[0-9a-f]{8}(?=  )", "<run id>", text)
    return [line.rstrip() for line in text.splitlines()]


def robodiag_env() -> dict[str, str]:
    path = os.pathsep.join([str(ROOT), str(ROOT / "plugins"), os.environ.get("PYTHONPATH", "")])
    return {**os.environ, "PYTHONPATH": path, "PYTHONUNBUFFERED": "1"}


def test_the_readme_is_short():
    assert len(README.read_text().splitlines()) <= 300


def test_the_opening_block_is_install_main_job_tests():
    info, code = FENCE.findall(README.read_text())[0]
    commands = [line.split("#")[0].strip() for line in code.splitlines() if line.strip()]
    assert commands == ['pip install -e ".[test]"',
                        "python -m robodiag +robot=beagle2 +stage=detect", "python -m pytest"]
    assert commands[1] in quick_start()[0][0]  # the main job is run below, as the quick start


def test_every_quick_start_command_runs_and_prints_what_the_readme_shows(tmp_path):
    pairs = quick_start()
    assert len(pairs) >= 2 and all(expected for _, expected in pairs)
    for commands, expected in pairs:
        output = []
        for command in commands:
            assert command.startswith("python -m robodiag "), command
            done = subprocess.run([sys.executable, *command.split()[1:],
                                   f"tracking.path={tmp_path / 'mlflow.db'}",
                                   f"tracking.artifacts={tmp_path / 'art'}"],
                                  cwd=tmp_path, env=robodiag_env(), stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True, timeout=300)
            assert done.returncode == 0, done.stdout[-2000:]
            output.append(done.stdout)
        actual = normalised("\n".join(output))
        at = 0
        for line in normalised(expected):
            if line == "...":
                continue
            assert line in actual[at:], f"{line!r} not printed (in order) by {commands}"
            at = actual.index(line, at) + 1


def test_the_test_command_collects_the_suite():
    """`python -m pytest` of the opening block: the suite collects (running it from inside
    itself would recurse; `.ci/run` runs it)."""
    done = subprocess.run([sys.executable, "-m", "pytest", "--collect-only", "-q",
                           "-p", "no:cacheprovider", "tests/test_repo_hygiene.py"],
                          cwd=ROOT, env=robodiag_env(), capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert re.search(r"\b\d+ tests? collected", done.stdout), done.stdout[-500:]


@pytest.mark.slow
def test_the_install_command_installs_into_a_fresh_environment(tmp_path):
    """`pip install -e ".[test]"` in a new venv (the dependencies from the caller's site
    packages, so no download): the console script and the plugins are there."""
    env_dir = tmp_path / "venv"
    venv.create(env_dir, system_site_packages=True, with_pip=True)
    python = env_dir / "bin" / "python"
    done = subprocess.run([str(python), "-m", "pip", "install", "--no-deps",
                           "--no-build-isolation", "--quiet", "-e", f"{ROOT}[test]"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    done = subprocess.run([str(env_dir / "bin" / "robodiag"), "--help"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and "beagle2" in done.stdout, done.stderr[-2000:]


# -- docs/results.md: each figure has its command next to it


def blocks(text: str) -> list[tuple[str, str]]:
    """(section title, paragraph) of a markdown text; a fenced block is its own paragraph."""
    out, title = [], ""
    for part in re.split(r"(```.*?```)", text, flags=re.S):
        if part.startswith("```"):
            out.append((title, part))
            continue
        for para in re.split(r"\n\s*\n", part):
            if para.strip().startswith("#"):
                title = para.strip().splitlines()[0]
                para = "\n".join(para.strip().splitlines()[1:])
            if para.strip():
                out.append((title, para))
    return out


FIGURE = re.compile(r"\d\.\d|\d+ ?/ ?\d+|\d ?%|\d+×")
COMMAND = re.compile(r"python -m (robodiag|pytest)\b|SPC_SEEDS=|pytest tests/")


def figures_without_command(text: str) -> list[str]:
    parts = blocks(text)
    missing = []
    for i, (title, para) in enumerate(parts):
        if not FIGURE.search(para) or COMMAND.search(para):
            continue
        near = [parts[j] for j in (i - 1, i + 1) if 0 <= j < len(parts) and parts[j][0] == title]
        if not any(COMMAND.search(p) for _, p in near):
            missing.append(f"{title}: {para.strip()[:100]}")
    return missing


def test_every_figure_of_the_results_has_its_command_next_to_it():
    assert RESULTS.is_file()
    missing = figures_without_command(RESULTS.read_text())
    assert not missing, "figures without a command in the paragraph or next to it:\n" + (
        "\n".join(missing))


def test_the_figure_check_finds_a_figure_without_command():
    text = "### A\n\nThe recall is 0.902 on 240 scenarios.\n\nAnother paragraph.\n"
    assert figures_without_command(text)
    assert not figures_without_command(text.replace("scenarios.", "scenarios "
                                                    "(`python -m robodiag +stage=x`)."))
