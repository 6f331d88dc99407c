"""Runs left RUNNING by a killed process are marked FAILED by the next run, and the store file
is judged before it is used (a folder, an empty file)."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robodiag import tracking
from robodiag.errors import BadInput, ConfigError


def _running_runs(db: Path) -> list[str]:
    """Ids of the RUNNING runs of the store at `db` (read-only; [] while it does not exist)."""
    if not db.is_file():
        return []
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as con:
            return [r[0] for r in con.execute("select run_uuid from runs where status = 'RUNNING'")]
    except sqlite3.DatabaseError:  # being created or migrated
        return []


def _gone_pid() -> int:
    """The PID of a process that has exited."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


@pytest.fixture
def tracker(tmp_path: Path):
    return tracking.MlflowTracker({"backend": "sqlite", "path": str(tmp_path / "mlflow.db"),
                                   "experiment": "reaper", "stale_after_hours": 24})


def _orphan(tracker, tags: dict[str, str]) -> str:
    """A RUNNING run with `tags`, as a killed process leaves it."""
    run = tracker.client.create_run(tracker.experiment_id, run_name="orphan", tags=tags)
    return run.info.run_id


def test_runs_of_a_gone_or_reused_pid_on_this_host_are_reaped_at_once(tracker) -> None:
    me = tracking.process_tags()
    gone = _orphan(tracker, {**me, tracking.PID_TAG: str(_gone_pid())})
    reused = _orphan(tracker, {**me, tracking.PROCESS_START_TAG: me[tracking.PROCESS_START_TAG]
                               + "0"})  # this PID, but another process's start time
    alive = _orphan(tracker, me)  # this very process: still running
    other_host = _orphan(tracker, {**me, tracking.HOST_TAG: "another-host",
                                   tracking.PID_TAG: str(_gone_pid())})
    parent = tracker.start_parent("next", {}, {}, "")
    runs = {r: tracker.client.get_run(r) for r in (gone, reused, alive, other_host)}
    for run_id in (gone, reused):
        assert runs[run_id].info.status == "FAILED"
        assert "no longer exists" in runs[run_id].data.tags[tracking.REAPED_TAG]
        assert runs[run_id].data.tags[tracking.REAPED_BY_TAG] == parent
    assert runs[alive].info.status == "RUNNING"
    assert runs[other_host].info.status == "RUNNING"  # other hosts wait for the 24 h rule
    own = tracker.client.get_run(parent).data.tags
    assert own[tracking.HOST_TAG] == me[tracking.HOST_TAG]
    assert own[tracking.PID_TAG] == str(os.getpid())
    if sys.platform.startswith("linux"):
        assert own[tracking.PROCESS_START_TAG] == tracking.process_start(os.getpid()) != ""


def test_a_folder_as_the_store_is_refused_at_once(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"tracking.path '.*' is a folder; give a file in it"):
        tracking.check_settings({"backend": "sqlite", "path": str(tmp_path)})
    assert not (tmp_path.parent / f"{tmp_path.name}.lock").exists()


def test_an_empty_store_file_is_refused_not_made_anew(tmp_path: Path) -> None:
    db = tmp_path / "mlflow.db"
    db.write_bytes(b"")
    with pytest.raises(BadInput, match=r"is empty \(0 bytes\): the runs it held are gone"):
        tracking.prepare_store({"backend": "sqlite", "path": str(db)})
    assert db.stat().st_size == 0


def test_a_fifo_as_the_store_is_refused(tmp_path: Path) -> None:
    os.mkfifo(tmp_path / "fifo.db")
    with pytest.raises(ConfigError, match="not a regular file"):
        tracking.check_settings({"backend": "sqlite", "path": str(tmp_path / "fifo.db")})


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads and writes any file")
def test_an_unreadable_store_file_is_refused(tmp_path: Path) -> None:
    db = tmp_path / "mlflow.db"
    db.write_bytes(b"SQLite format 3\x00")
    db.chmod(0)
    with pytest.raises(BadInput, match="cannot be read and written"):
        tracking.check_settings({"backend": "sqlite", "path": str(db)})


@pytest.mark.slow
def test_kill_9_of_a_running_detect_is_reaped_by_the_next_run(tmp_path: Path) -> None:
    db = tmp_path / "mlflow.db"
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    common = [f"tracking.path={db}", "quiet=true"]
    proc = subprocess.Popen([sys.executable, "-m", "robodiag", "+robot=beagle2", "+stage=detect",
                             *common, f"hydra.run.dir={tmp_path / 'killed'}"], cwd=tmp_path,
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        # wait (structurally) until the store shows the detect's runs RUNNING
        while not _running_runs(db):
            assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
            time.sleep(0.1)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    dead = _running_runs(db)
    assert dead, "the killed run stayed RUNNING"
    next_run = subprocess.run([sys.executable, "-m", "robodiag", "+robot=beagle2",
                               "+stage=acquire", "acquire.cycles=2", *common,
                               f"hydra.run.dir={tmp_path / 'next'}"], cwd=tmp_path, env=env,
                              capture_output=True, text=True, timeout=600)
    assert next_run.returncode == 0, next_run.stderr
    import json

    parent = json.loads((tmp_path / "next" / "summary.json").read_text())["run_ids"]["parent"]
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{db}")
    for run_id in dead:
        run = client.get_run(run_id)
        assert run.info.status == "FAILED"
        assert "no longer exists" in run.data.tags[tracking.REAPED_TAG]
        assert run.data.tags[tracking.REAPED_BY_TAG] == parent  # reaped within the next run
    assert not _running_runs(db)
