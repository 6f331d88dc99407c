"""What robodiag's runs say in MLflow, how their artifacts are stored, and one computation per
fingerprint across parallel jobs (test-only plugins, a session store)."""

from __future__ import annotations

import hashlib
import json
import multiprocessing
import os
from collections import defaultdict
from pathlib import Path

import pytest
import toy_plugins  # noqa: F401  (registers the toy plugins)

import robodiag
from robodiag.store_content import CONTENT_DIR
from robodiag.tracking_verdicts import DESCRIPTION_TAG, verdict_tags

CONF = str(Path(__file__).resolve().parent / "conf")


def run(*overrides: str, tracking: list[str], run_dir: list[str]) -> dict:
    return robodiag.run(["--config-dir", CONF, "+robot=toy", *tracking, *run_dir, *overrides])


def client(store: Path):
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri=f"sqlite:///{store / 'mlflow.db'}")


def test_verdicts_are_strings_a_table_can_show():
    assert verdict_tags({"fault_detected": True, "diagnosis": "friction_j5",
                         "rhi_level": "slight aging", "weakest_joint": 5,
                         "model_name": "robodiag-delta", "model_version": 3}) == {
        "verdict": "FAULT", "diagnosis": "friction_j5", "rhi_level": "slight aging",
        "joint": "5", "model": "robodiag-delta v3"}
    assert verdict_tags({"fault_detected": False, "faulty": [1, 2]}) == {"verdict": "OK"}
    assert verdict_tags({"reference_cycles": 10}) == {}


def test_runs_carry_verdicts_chosen_settings_source_and_a_description(
        tracking_args, run_dir_args, store_dir):
    summary = run("+stage=detect", "ext.toy.n=6", "ext.toy.limit=1.0", "force=true",
                  tracking=tracking_args, run_dir=run_dir_args)
    assert summary["fault_detected"] is True
    c = client(store_dir)
    parent = c.get_run(summary["run_ids"]["parent"])
    detect = c.get_run(summary["run_ids"]["detect"])
    assert detect.data.tags["verdict"] == parent.data.tags["verdict"] == "FAULT"
    # the settings asked for, not the whole resolved config (robot, pipeline, every group)
    assert parent.data.params == {"ext.toy.n": "6", "ext.toy.limit": "1.0"}
    assert "robot.name" not in parent.data.params and "pipeline.stages.acquire" not in (
        parent.data.params)
    assert "FAULT DETECTED" in parent.data.tags[DESCRIPTION_TAG]
    assert "ext.toy.n=6" in parent.data.tags[DESCRIPTION_TAG]
    assert "\n" not in detect.data.tags[DESCRIPTION_TAG]
    assert parent.data.tags["mlflow.source.type"] == "LOCAL"
    if (Path(robodiag.__file__).parents[1] / ".git").exists():
        assert len(parent.data.tags["mlflow.source.git.commit"]) == 40
    links = summary["ui_runs"], summary["ui_run"]
    assert all("workflowType=machine_learning" in link for link in links)
    assert summary["ui_run"].endswith(
        f"/runs/{summary['run_ids']['parent']}?workflowType=machine_learning")


def test_the_printed_links_use_the_configured_port(tracking_args, run_dir_args):
    summary = run("+stage=acquire", "tracking.ui_port=5123", tracking=tracking_args,
                  run_dir=run_dir_args)
    assert summary["ui_runs"].startswith("http://127.0.0.1:5123/#/experiments/")
    assert summary["ui_command"].endswith("--port 5123")


def test_a_recording_is_a_dataset_input_with_its_content_digest(store_dir):
    from robodiag.store_sqlite import SqliteRuns
    from robodiag.tracking_datasets import Dataset

    runs = SqliteRuns.open(store_dir / "mlflow.db", "robodiag")
    run_id = runs.create_run("reads a recording", {})
    dataset = Dataset("recordings", "0123456789abcdef0123", "robodiag_artifact",
                      json.dumps({"uri": "runs:/x/artifacts/recordings.rec.npz"}),
                      json.dumps({"mlflow_colspec": [{"name": "q1", "type": "double"}]}),
                      json.dumps({"cycles": 3}))
    runs.log_dataset(run_id, dataset)
    runs.log_dataset(run_id, dataset)  # once per run
    runs.set_terminated(run_id, "FINISHED")
    inputs = client(store_dir).get_run(run_id).inputs.dataset_inputs
    assert [(i.dataset.name, i.dataset.digest) for i in inputs] == [
        ("recordings", "0123456789abcdef0123")]
    assert inputs[0].tags[0].key == "mlflow.data.context"


def _files(root: Path) -> list[Path]:
    return [p for p in root.rglob("*") if p.is_file()]


def test_identical_artifacts_are_stored_once_and_reuse_shows_them(
        tracking_args, run_dir_args, store_dir, tmp_path):
    first = run("+stage=baseline", "ext.toy.n=13", "force=true", tracking=tracking_args,
                run_dir=run_dir_args)
    second = run("+stage=baseline", "ext.toy.n=13", "force=true", tracking=tracking_args,
                 run_dir=[f"hydra.run.dir={tmp_path / 'again'}", "quiet=true"])
    reused = run("+stage=baseline", "ext.toy.n=13", tracking=tracking_args,
                 run_dir=[f"hydra.run.dir={tmp_path / 'reused'}", "quiet=true"])
    assert reused["stages"]["baseline"]["reused"] is True
    root = store_dir / "mlartifacts"
    by_content: dict[str, set[tuple[int, int]]] = defaultdict(set)
    mine = {r for s in (first, second, reused) for r in s["run_ids"].values()}
    for path in [p for r in mine for p in _files(root / r)]:
        info = path.stat()
        by_content[hashlib.sha256(path.read_bytes()).hexdigest()].add(
            (info.st_dev, info.st_ino))
    assert by_content and all(len(inodes) == 1 for inodes in by_content.values()), (
        "identical bytes stored twice")
    # the two computing runs and the reusing one name one stored copy of doubled.txt
    names = [root / s["run_ids"]["baseline"] / "artifacts" / "doubled.txt"
             for s in (first, second, reused)]
    assert len({os.stat(p).st_ino for p in names}) == 1
    run_dir_copy = tmp_path / "run" / "stages" / "baseline" / "files" / "doubled.txt"
    assert os.path.samefile(run_dir_copy, names[0])  # the run dir holds a link, not a copy
    assert (root / CONTENT_DIR).is_dir()


def _job(args: list[str], out: str) -> None:
    summary = robodiag.run(args)
    Path(out).write_text(json.dumps(summary["stages"]["acquire"]))


@pytest.mark.slow
def test_parallel_jobs_with_one_fingerprint_compute_it_once(tracking_args, store_dir,
                                                             tmp_path):
    """Two jobs started together on one result: one computes it (the stage takes a few
    seconds), the other waits for its lock and reuses it."""
    ctx = multiprocessing.get_context("fork")
    jobs = []
    for n in range(2):
        args = ["--config-dir", CONF, "+robot=toy", "+stage=acquire", "ext.toy.n=21",
                "ext.toy.sleep=3", *tracking_args, f"hydra.run.dir={tmp_path / f'job{n}'}",
                "quiet=true"]
        jobs.append(ctx.Process(target=_job, args=(args, str(tmp_path / f"job{n}.json"))))
    for job in jobs:
        job.start()
    for job in jobs:
        job.join(300)
    assert [job.exitcode for job in jobs] == [0, 0]
    stages = [json.loads((tmp_path / f"job{n}.json").read_text()) for n in range(2)]
    assert sorted(s["reused"] for s in stages) == [False, True]
    fp = stages[0]["fingerprint"]
    assert stages[1]["fingerprint"] == fp
    computed = client(store_dir).search_runs(
        [client(store_dir).get_experiment_by_name("robodiag").experiment_id],
        f"tags.fingerprint = '{fp}' and tags.`robodiag.computed` = 'true'")
    assert len(computed) == 1
