"""Signals, killed runs, damaged stores, a dying server, damaged caches, sweeps that judge."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
import toy_plugins  # noqa: F401  (registers the toy plugins)
from mlflow_server_support import mlflow_process
from toy_plugins import calls

import robodiag
from robodiag.errors import BadInput

TESTS = Path(__file__).resolve().parent
CONF = str(TESTS / "conf")
#: Runs robodiag's CLI with the toy plugins registered, in a child process.
TOY_CLI = ("import sys; sys.path.insert(0, {tests!r}); import toy_plugins; "
           "from robodiag.command_tuning import tune_for_command; tune_for_command(); "
           "from robodiag.cli import main; sys.exit(main(sys.argv[1:]))")  # as the command


def _as_from_a_terminal() -> None:
    """Ctrl-C's default action, as in a terminal: a suite started in the background (``&``)
    ignores SIGINT, and its children would inherit that."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def toy_process(*args: str, cwd: Path) -> subprocess.Popen:
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    return subprocess.Popen(
        [sys.executable, "-c", TOY_CLI.format(tests=str(TESTS)), "--config-dir", CONF,
         "+robot=toy", *args], cwd=cwd, env=env, stderr=subprocess.PIPE, text=True,
        preexec_fn=_as_from_a_terminal)


def wait_for_line(proc: subprocess.Popen, fragment: str, timeout: float = 60.0) -> list[str]:
    """Read the child's stderr until a line holds `fragment`."""
    lines: list[str] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if fragment in line:
            return lines
    proc.kill()
    raise AssertionError(f"never saw {fragment!r}: {''.join(lines)}")


def client(store: Path):
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri=f"sqlite:///{store / 'mlflow.db'}")


def runs_of(store: Path, run_ids: list[str]) -> dict[str, str]:
    c = client(store)
    return {rid: c.get_run(rid).info.status for rid in run_ids}


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_signal_mid_stage_marks_runs_failed(sig, code, tmp_path, store_dir, tracking_args):
    run_dir = tmp_path / "run"
    proc = toy_process("+stage=detect", "force=true", "ext.toy.sleep=60",
                       f"hydra.run.dir={run_dir}", *tracking_args, cwd=tmp_path)
    wait_for_line(proc, "toy.make: sleeping")
    proc.send_signal(sig)
    err = proc.communicate(timeout=60)[1]
    assert proc.returncode == code, err
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["status"] == "failed"
    statuses = runs_of(store_dir, [summary["run_ids"]["parent"]] + [
        i["run_id"] for i in summary["stages"].values()])
    ids = [summary["run_ids"]["parent"]]
    # the stage that was interrupted is not in summary["stages"] (it never finished): find it
    c = client(store_dir)
    exp = c.get_experiment_by_name("robodiag").experiment_id
    children = c.search_runs([exp], f"tags.mlflow.parentRunId = '{ids[0]}'")
    assert children, "the interrupted stage run must exist"
    statuses.update({r.info.run_id: r.info.status for r in children})
    assert set(statuses.values()) == {"FAILED"}, statuses


def test_stale_running_runs_are_reaped(tmp_path, store_dir, tracking_args, run_dir_args):
    c = client(store_dir)
    exp = c.get_experiment_by_name("robodiag").experiment_id
    old = c.create_run(exp, start_time=int((time.time() - 3 * 3600) * 1000), run_name="killed")
    young = c.create_run(exp, run_name="still running elsewhere")
    robodiag.run(["--config-dir", CONF, "+robot=toy", "+stage=acquire", "force=true",
                  "tracking.stale_after_hours=2", *tracking_args, *run_dir_args])
    assert c.get_run(old.info.run_id).info.status == "FAILED"
    assert "robodiag.reaped" in c.get_run(old.info.run_id).data.tags
    assert c.get_run(young.info.run_id).info.status == "RUNNING"
    c.set_terminated(young.info.run_id)


#: A child that creates a store and is killed (SIGKILL, no clean-up runs) inside the creation:
#: half-way through the copy of the migrated template, or with the copy whole but not renamed.
KILLED_CREATION = """
import os, shutil, signal
import robodiag.store_template as st
from robodiag.tracking import prepare_store

def die(*args, **kwargs):
    os.kill(os.getpid(), signal.SIGKILL)

def half_copy(src, dst, *args, **kwargs):
    data = open(src, "rb").read()
    with open(dst, "wb") as out:
        out.write(data[: len(data) // 2])
        out.flush()
    die()

if {point!r} == "copy":
    st.shutil.copyfile = half_copy
else:
    st.os.replace = die
prepare_store({{"backend": "sqlite", "path": {db!r}}})
"""


@pytest.mark.parametrize("point", ["copy", "rename"])
def test_killed_store_creation_leaves_no_broken_store(tmp_path, point):
    db = tmp_path / "store" / "mlflow.db"
    proc = subprocess.run([sys.executable, "-c", KILLED_CREATION.format(point=point,
                                                                         db=str(db))])
    assert proc.returncode == -signal.SIGKILL  # killed inside the creation, as planned
    assert list(db.parent.glob("mlflow.db.creating-*"))  # the killed creation's leftover
    assert not db.exists()  # a store appears only once it is complete

    from robodiag.store_template import schema_revision, template_revision
    from robodiag.tracking import prepare_store

    uri, exp_id = prepare_store({"backend": "sqlite", "path": str(db)})
    assert db.exists() and exp_id and schema_revision(db) == template_revision()
    assert not list(db.parent.glob("mlflow.db.creating-*"))


def _downgrade(db: Path) -> None:
    with sqlite3.connect(db) as con:
        con.execute("update alembic_version set version_num = '0a8213491aaa'")


def test_incomplete_store_without_runs_is_recreated(tmp_path, store_dir):
    from robodiag.tracking import prepare_store

    db = tmp_path / "mlflow.db"
    db.write_bytes((store_dir / "mlflow.db").read_bytes())
    with sqlite3.connect(db) as con:
        con.execute("delete from runs")
    _downgrade(db)
    prepare_store({"backend": "sqlite", "path": str(db)})
    assert len(list(tmp_path.glob("mlflow.db.incomplete-*"))) == 1
    prepare_store({"backend": "sqlite", "path": str(db)})  # the new one is complete


def test_incomplete_store_with_runs_gets_the_exact_remedy(tmp_path, store_dir, tracking_args,
                                                          run_dir_args):
    from robodiag.tracking import prepare_store

    robodiag.run(["--config-dir", CONF, "+robot=toy", "+stage=acquire", *tracking_args,
                  *run_dir_args])
    db = tmp_path / "mlflow.db"
    db.write_bytes((store_dir / "mlflow.db").read_bytes())
    _downgrade(db)
    with pytest.raises(BadInput, match="mlflow db upgrade sqlite:///") as info:
        prepare_store({"backend": "sqlite", "path": str(db)})
    assert "holds" in str(info.value) and str(db) in str(info.value)
    assert db.exists() and not list(tmp_path.glob("mlflow.db.incomplete-*"))


@pytest.mark.slow  # starts an MLflow server (~10-40 s)
def test_server_killed_mid_run_keeps_the_results(tmp_path):
    with mlflow_process("server", "--backend-store-uri", f"sqlite:///{tmp_path / 'server.db'}",
                        "--artifacts-destination", str(tmp_path / "server-art"),
                        "--workers", "1") as (server, port):
        run_dir = tmp_path / "run"
        proc = toy_process("+stage=baseline", "ext.toy.sleep=2", "tracking=server",
                           f"tracking.uri=http://127.0.0.1:{port}",
                           f"hydra.run.dir={run_dir}", cwd=tmp_path)
        wait_for_line(proc, "toy.make: sleeping", timeout=90)
        os.killpg(server.pid, signal.SIGKILL)
        err = proc.communicate(timeout=120)[1].strip()
    assert proc.returncode == 2, err
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert f"http://127.0.0.1:{port}" in err and str(run_dir / "stages") in err, err
    assert (run_dir / "stages" / "acquire" / "logged" / "artifacts").is_dir()
    assert json.loads((run_dir / "summary.json").read_text())["status"] == "failed"


def test_reused_judging_stage_without_summary_is_recomputed(tmp_path, store_dir, tracking_args,
                                                            run_dir_args):
    """Damage the stored summary of a finished judging run: it is computed again, not trusted
    (a cached verdict-less result would let a faulty robot exit 0 with fail_on_fault)."""
    from robodiag.registry import get_stage

    stage = get_stage("toy.judge")
    object.__setattr__(stage, "cache", True)  # the toy judge normally always runs
    try:
        args = ["--config-dir", CONF, "+robot=toy", "+stage=detect", "ext.toy.limit=1.0",
                "ext.toy.n=9", *tracking_args, *run_dir_args]
        first = robodiag.run(args)
        c = client(store_dir)
        source = first["run_ids"]["detect"]
        artifacts = Path(c.get_run(source).info.artifact_uri.removeprefix("file://"))
        (artifacts / "artifacts" / "summary.json").unlink()
        calls.clear()
        with pytest.raises(robodiag.runner.FaultDetected):
            robodiag.run([*args, "fail_on_fault=true"])
        assert calls["judge"] == 1
    finally:
        object.__setattr__(stage, "cache", False)


def test_sweep_with_fail_on_fault_runs_every_job_then_exits_3(tmp_path, tracking_args):
    proc = toy_process("-m", "+stage=detect", "ext.toy.limit=1.0", "ext.toy.n=3,4,5",
                       "fail_on_fault=true", f"hydra.sweep.dir={tmp_path / 'sweep'}",
                       *tracking_args, cwd=tmp_path)
    err = proc.communicate(timeout=180)[1]
    assert proc.returncode == 3, err
    jobs = sorted((tmp_path / "sweep").glob("*/summary.json"))
    assert len(jobs) == 3, err
    assert all(json.loads(j.read_text())["fault_detected"] for j in jobs)
    assert "fault detected in 3 job(s)" in err


def test_swapped_stored_artifacts_are_recomputed(tmp_path, store_dir, tracking_args,
                                                 run_dir_args):
    """Two valid artifacts of the same type, swapped in the store: both are refused on reuse
    (each is checked against the digest its computing run recorded) and computed again."""
    args = ["--config-dir", CONF, "+robot=toy", "+stage=acquire", *tracking_args,
            *run_dir_args]
    c = client(store_dir)
    paths = []
    for n in (21, 22):  # force: computed here, whatever the shared store holds already
        run_id = robodiag.run([*args, f"ext.toy.n={n}", "force=true"])["run_ids"]["acquire"]
        root = Path(c.get_run(run_id).info.artifact_uri.removeprefix("file://"))
        paths.append(next(root.glob("artifacts/numbers.*")))
    a, b = (p.read_bytes() for p in paths)
    paths[0].write_bytes(b)
    paths[1].write_bytes(a)
    calls.clear()
    summary = robodiag.run([*args, "ext.toy.n=21"])
    assert calls["make"] == 1 and summary["stages"]["acquire"]["reused"] is False


def test_an_unwritable_artifact_store_is_named(tmp_path, capsys, monkeypatch):
    from robodiag.cli import main

    blocker = tmp_path / "artifacts-file"
    blocker.write_text("not a folder")
    monkeypatch.chdir(tmp_path)
    code = main(["--config-dir", CONF, "+robot=toy", "+stage=acquire",
                 f"tracking.path={tmp_path / 'm.db'}", f"tracking.artifacts={blocker}",
                 f"hydra.run.dir={tmp_path / 'run'}", "quiet=true"])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and str(blocker) in err and "hydra.run.dir" not in err


def test_a_sweep_judges_only_its_own_jobs(tmp_path, tracking_args):
    """A second sweep into the same sweep dir is not failed by the first sweep's verdicts."""
    sweep = f"hydra.sweep.dir={tmp_path / 'sweep'}"
    first = toy_process("-m", "+stage=detect", "ext.toy.limit=1.0", "ext.toy.n=3,4",
                        "fail_on_fault=true", sweep, *tracking_args, cwd=tmp_path)
    assert first.wait(timeout=180) == 3
    second = toy_process("-m", "+stage=detect", "ext.toy.limit=1000", "ext.toy.n=3",
                         "fail_on_fault=true", sweep, *tracking_args, cwd=tmp_path)
    err = second.communicate(timeout=180)[1]
    assert second.returncode == 0, err
