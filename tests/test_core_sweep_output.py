"""A sweep's output: every job line carries its job label, a closing table follows, and the
sweep dir gets a summary.json listing the jobs."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from robodiag.sweep_report import LinePrefix, SweepJob, close_sweep, job_labels

CHEAP_SWEEP = ["+robot=beagle2", "+stage=detect", "tracking=none",
               "acquire.reference_cycles=2"]


def _sweep(tmp_path: Path, *extra: str) -> tuple[subprocess.CompletedProcess, Path]:
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    sweep_dir = tmp_path / "sweep"
    proc = subprocess.run([sys.executable, "-m", "robodiag", "-m", *CHEAP_SWEEP, *extra,
                           "schedule.work_hours=1,2,3", f"hydra.sweep.dir={sweep_dir}"],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc, sweep_dir


def _check_sweep_output(proc: subprocess.CompletedProcess, sweep_dir: Path) -> None:
    labels = [f"[job {n} schedule.work_hours={n + 1}] " for n in range(3)]
    for label, n in zip(labels, range(3), strict=True):
        mine = [line for line in proc.stdout.splitlines() if line.startswith(label)]
        assert any("FAULT DETECTED" in line for line in mine), proc.stdout
        assert f"{label}robodiag: summary {sweep_dir / str(n) / 'summary.json'}" in mine
    # every line a job printed carries its label: the rest is Hydra's launch log (each job's
    # header) and the closing table
    for line in proc.stderr.splitlines():
        assert any(line.startswith(label) for label in labels) or "[HYDRA]" in line, line
    table = [line for line in proc.stdout.splitlines()
             if not any(line.startswith(label) for label in labels) and "[HYDRA]" not in line]
    assert table[0].startswith("robodiag: sweep of 3 job(s)"), table
    assert table[1].split() == ["job", "overrides", "verdict", "figures", "summary"]
    for n, row in enumerate(table[2:5]):
        assert row.split()[:3] == [str(n), f"schedule.work_hours={n + 1}", "FAULT"], row
        assert row.endswith(f"{n}/summary.json") and "reaction=emergency_stop" in row
    assert table[5] == f"robodiag: sweep summary {sweep_dir / 'summary.json'}"
    listing = json.loads((sweep_dir / "summary.json").read_text())
    assert [job["num"] for job in listing["jobs"]] == [0, 1, 2]
    assert [job["varying"] for job in listing["jobs"]] == [
        [f"schedule.work_hours={n}"] for n in (1, 2, 3)]
    for job in listing["jobs"]:
        assert job["verdict"] == "FAULT"
        summary = json.loads(Path(job["summary"]).read_text())
        assert summary["fault_detected"] is True
        assert Path(summary["run_dir"]) == sweep_dir / str(job["num"])


def test_a_three_job_sweep_labels_its_lines_and_closes_with_a_table(tmp_path):
    proc, sweep_dir = _sweep(tmp_path)
    _check_sweep_output(proc, sweep_dir)


@pytest.mark.slow
def test_the_joblib_launcher_labels_and_tables_the_same(tmp_path):
    proc, sweep_dir = _sweep(tmp_path, "hydra/launcher=joblib", "hydra.launcher.n_jobs=2")
    _check_sweep_output(proc, sweep_dir)


def test_labels_name_what_tells_the_jobs_apart():
    jobs = [["+robot=a", "x=1", "y=p"], ["+robot=a", "x=2", "y=p"], ["+robot=a", "x=1", "y=q"]]
    assert job_labels(jobs) == ["job 0 x=1 y=p", "job 1 x=2 y=p", "job 2 x=1 y=q"]
    assert job_labels([["+robot=a"]]) == ["job 0"]
    assert job_labels([["k=" + "\x1b" * 80], ["k=1"]])[0].isprintable()


class _Writes(io.StringIO):
    """A stream that records each write it gets."""

    def __init__(self) -> None:
        super().__init__()
        self.writes: list[str] = []

    def write(self, text: str) -> int:
        self.writes.append(text)
        return super().write(text)


def test_the_prefix_starts_every_line_whatever_the_writes():
    out = _Writes()
    stream = LinePrefix(out, "[job 1] ")
    stream.write("one\ntw")
    stream.write("o\n\nthree")
    stream.write("\n")
    assert out.getvalue() == "[job 1] one\n[job 1] two\n[job 1] \n[job 1] three\n"
    # whole lines only, each in one write: parallel jobs' lines never mix within a line
    assert all(w.endswith("\n") for w in out.writes)
    stream.write("partial")
    stream.flush()
    stream.write(" end\nnext\n")
    assert out.getvalue().endswith("[job 1] partial end\n[job 1] next\n")


def test_a_job_without_a_summary_of_this_sweep_is_said_so(tmp_path, capsys):
    done, stale, lost = (tmp_path / d for d in ("0", "1", "2"))
    for folder, status in ((done, "finished"), (stale, "finished")):
        folder.mkdir()
        (folder / "summary.json").write_text(json.dumps(
            {"status": status, "fault_detected": False, "accuracy": 0.5}))
    os.utime(stale / "summary.json", (1, 1))  # written before this sweep started
    jobs = [SweepJob(n, ("a=1", f"b={n}"), f"job {n}", str(d))
            for n, d in enumerate((done, stale, lost))]
    target = close_sweep(jobs, tmp_path, since=1000.0)
    rows = capsys.readouterr().out.splitlines()[2:5]
    assert [r.split()[2] for r in rows[:1]] == ["ok"] and "accuracy=0.5" in rows[0]
    assert "no summary" in rows[1] and "no summary" in rows[2]
    verdicts = [j["verdict"] for j in json.loads(target.read_text())["jobs"]]
    assert verdicts == ["ok", "no summary", "no summary"]
