"""The DAG runner with test-only plugins: order, reuse, force, failure, tracking."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import toy_plugins  # noqa: F401  (registers the toy plugins)
from toy_plugins import calls

import robodiag
from robodiag.errors import ConfigError, DataError, PipelineError
from robodiag.runner import FaultDetected, StageFailed

CONF = str(Path(__file__).resolve().parent / "conf")


def run(*overrides: str, tracking: list[str], run_dir: list[str]) -> dict:
    return robodiag.run(["--config-dir", CONF, "+robot=toy", *tracking, *run_dir, *overrides])


def mlflow_client(store: Path):
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri=f"sqlite:///{store / 'mlflow.db'}")


def test_ancestors_run_once_in_order(tracking_args, run_dir_args, tmp_path):
    calls.clear()
    summary = run("+stage=detect", "force=true", "ext.toy.n=7", tracking=tracking_args,
                  run_dir=run_dir_args)
    assert list(summary["stages"]) == ["acquire", "baseline", "detect"]
    assert calls == {"make": 1, "double": 1, "judge": 1}
    assert summary["status"] == "finished"
    assert summary["total"] == pytest.approx(2 * sum(range(7)))
    assert summary["fault_detected"] is False
    on_disk = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert on_disk["run_ids"] == summary["run_ids"]
    assert (tmp_path / "run" / "stages" / "baseline" / "files" / "doubled.txt").is_file()


def test_reuse_and_force(tracking_args, run_dir_args, store_dir):
    calls.clear()
    first = run("+stage=baseline", "ext.toy.n=11", tracking=tracking_args, run_dir=run_dir_args)
    computed = dict(calls)
    second = run("+stage=baseline", "ext.toy.n=11", tracking=tracking_args, run_dir=run_dir_args)
    assert dict(calls) == computed, "a reused result must not be recomputed"
    assert second["stages"]["baseline"]["reused"] is True
    assert second["stages"]["baseline"]["reused_from"] == first["run_ids"]["baseline"]
    assert second["stages"]["baseline"]["fingerprint"] == first["stages"]["baseline"]["fingerprint"]
    run("+stage=baseline", "ext.toy.n=11", "force=true", tracking=tracking_args,
        run_dir=run_dir_args)
    assert calls["double"] == computed["double"] + 1 and calls["make"] == computed["make"] + 1
    # another config value is another fingerprint: computed again
    third = run("+stage=baseline", "ext.toy.n=12", tracking=tracking_args, run_dir=run_dir_args)
    assert third["stages"]["baseline"]["reused"] is False
    # a reused stage downstream of a changed one is recomputed (input fingerprints)
    fourth = run("+stage=baseline", "ext.toy.n=11", "schedule.work_hours=3", tracking=tracking_args,
                 run_dir=run_dir_args)
    assert fourth["stages"]["acquire"]["reused"] is True
    assert fourth["stages"]["baseline"]["reused"] is False


def test_parent_nested_runs_and_tags(tracking_args, run_dir_args, store_dir):
    summary = run("+stage=detect", "ext.toy.n=5", "force=true", tracking=tracking_args,
                  run_dir=run_dir_args)
    client = mlflow_client(store_dir)
    parent = client.get_run(summary["run_ids"]["parent"])
    assert parent.info.status == "FINISHED"
    assert parent.data.tags["robot"] == "toy" and parent.data.tags["pipeline"] == "toy"
    assert parent.data.tags["component.rules"] == "toy_rules"
    assert "component.bounds" not in parent.data.tags  # no planned stage reads bounds
    assert "code_version" in parent.data.tags
    assert parent.data.params["ext.toy.n"] == "5"
    for name in ("acquire", "baseline", "detect"):
        child = client.get_run(summary["run_ids"][name])
        assert child.data.tags["mlflow.parentRunId"] == parent.info.run_id
        assert child.data.tags["stage"] == name
        assert child.data.tags["fingerprint"] == summary["stages"][name]["fingerprint"]
        assert child.info.status == "FINISHED"
    assert client.get_run(summary["run_ids"]["acquire"]).data.metrics["n"] == 5.0
    assert client.get_run(summary["run_ids"]["detect"]).data.tags["component.rules"] == "toy_rules"
    assert "component.rules" not in client.get_run(summary["run_ids"]["acquire"]).data.tags
    arts = [a.path for a in client.list_artifacts(summary["run_ids"]["baseline"], "artifacts")]
    assert "artifacts/doubled.npz" in arts


def test_failing_stage_marks_runs_failed_and_leaves_nothing_trusted(
    tracking_args, run_dir_args, store_dir, tmp_path
):
    with pytest.raises(StageFailed, match="toy failure"):
        run("+stage=train", "ext.toy.n=3", "force=true", tracking=tracking_args,
            run_dir=run_dir_args)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["status"] == "failed"
    client = mlflow_client(store_dir)
    parent = client.get_run(summary["run_ids"]["parent"])
    assert parent.info.status == "FAILED"
    failed = client.search_runs(
        [parent.info.experiment_id],
        f"tags.mlflow.parentRunId = '{parent.info.run_id}' and tags.stage = 'train'")
    assert [r.info.status for r in failed] == ["FAILED"]
    assert "robodiag.computed" not in failed[0].data.tags
    assert not (tmp_path / "run" / "stages" / "train").exists()
    assert not list((tmp_path / "run" / "stages").glob(".*tmp"))


def test_bad_data_in_stage_is_bad_input(tracking_args, run_dir_args):
    with pytest.raises(DataError, match="ext.toy.n must be >= 0"):
        run("+stage=acquire", "ext.toy.n=-1", tracking=tracking_args, run_dir=run_dir_args)


def test_fail_on_fault(tracking_args, run_dir_args):
    summary = run("+stage=detect", "ext.toy.limit=1.0", tracking=tracking_args,
                  run_dir=run_dir_args)
    assert summary["fault_detected"] is True
    with pytest.raises(FaultDetected):
        run("+stage=detect", "ext.toy.limit=1.0", "fail_on_fault=true", tracking=tracking_args,
            run_dir=run_dir_args)


def test_tracking_none_logs_nothing(run_dir_args):
    summary = robodiag.run(["--config-dir", CONF, "+robot=toy", "+stage=baseline",
                            "tracking=none", *run_dir_args])
    assert summary["run_ids"] == {"parent": None, "acquire": None, "baseline": None}


@pytest.mark.parametrize(
    ("pipeline", "message"),
    [
        ("toy_cycle", "cycle: detect -> acquire -> detect"),
        ("toy_missing", "needs 'doubled' but no stage makes it"),
        ("toy_mistyped", "needs 'numbers' as recording, but stage 'acquire' makes it as numbers"),
    ],
)
def test_dag_errors_before_anything_runs(pipeline, message, run_dir_args):
    calls.clear()
    with pytest.raises(PipelineError, match=message):
        robodiag.run(["--config-dir", CONF, "+robot=toy", f"pipeline={pipeline}",
                      "+stage=detect", "tracking=none", *run_dir_args])
    assert not calls


def test_component_params_checked(run_dir_args):
    base = ["--config-dir", CONF, "+robot=toy", "+stage=acquire", "tracking=none", *run_dir_args]
    with pytest.raises(ConfigError, match="unknown parameter 'kk'.*allowed: k, z, label"):
        robodiag.run([*base, "+rules.kk=3"])
    with pytest.raises(ConfigError, match="wrong type for 'k'"):
        robodiag.run([*base, "rules.k=abc"])
    with pytest.raises(ConfigError, match="unknown rules 'nope'; registered rules plugins:"):
        robodiag.run([*base, "rules.name=nope"])


def test_registry_create_checks_params():
    from robodiag import registry

    comp = registry.create("rules", "toy_rules", k=5, z=2.5)
    assert (comp.k, comp.z) == (5, 2.5)
    with pytest.raises(ConfigError, match="wrong type for 'z'"):
        registry.create("rules", "toy_rules", z="x")
    with pytest.raises(ConfigError, match="unknown plugin kind"):
        registry.create("nokind", "x")


def test_follow_ups_run_on_their_condition(run_dir_args):
    base = ["--config-dir", CONF, "+robot=toy", "+stage=detect", "tracking=none", *run_dir_args]
    calls.clear()
    quiet = robodiag.run(base)
    assert "follow_up" not in quiet and calls["after"] == 0
    due = robodiag.run([*base, "schedule.work_hours=600", "ext.toy.limit=1e9"])
    assert due["follow_up"] == {"when": "schedule.health_due", "run": "report", "status": "run"}
    assert due["after_ran"] is True and calls["after"] == 1
    assert list(due["stages"]) == ["acquire", "baseline", "detect", "report"]
    alarm = robodiag.run([*base, "schedule.work_hours=600", "ext.toy.limit=1.0"])
    assert alarm["follow_up"]["run"] == "diagnose"
    assert alarm["follow_up"]["status"] == "not in pipeline" and calls["after"] == 1


def test_stage_checks_run_before_anything(run_dir_args):
    calls.clear()
    with pytest.raises(ConfigError, match="ext.toy.limit must be >= 0"):
        robodiag.run(["--config-dir", CONF, "+robot=toy", "+stage=report", "tracking=none",
                      "ext.toy.limit=-1", *run_dir_args])
    assert not calls


def test_a_changed_source_file_is_recomputed(tracking_args, run_dir_args, tmp_path):
    source = tmp_path / "log.txt"
    source.write_text("first")
    args = ("+stage=baseline", f"+ext.toy.file={source}", "ext.toy.n=21")
    first = run(*args, tracking=tracking_args, run_dir=run_dir_args)
    again = run(*args, tracking=tracking_args, run_dir=run_dir_args)
    assert again["stages"]["baseline"]["reused"] is True
    source.write_text("second")
    changed = run(*args, tracking=tracking_args, run_dir=run_dir_args)
    assert changed["stages"]["baseline"]["reused"] is False
    fingerprints = (changed["stages"]["baseline"]["fingerprint"],
                    first["stages"]["baseline"]["fingerprint"])
    assert fingerprints[0] != fingerprints[1]


def test_unchanged_inputs_are_reused_downstream(tracking_args, run_dir_args):
    """toy.make reads `compare`, but its output does not depend on compare.max_runs."""
    first = run("+stage=baseline", "ext.toy.n=17", "compare.max_runs=5",
                tracking=tracking_args, run_dir=run_dir_args)
    calls.clear()
    second = run("+stage=baseline", "ext.toy.n=17", "compare.max_runs=6",
                 tracking=tracking_args, run_dir=run_dir_args)
    assert second["stages"]["acquire"]["reused"] is False and calls["make"] == 1
    assert second["stages"]["baseline"]["reused"] is True and calls["double"] == 0
    assert second["stages"]["baseline"]["reused_from"] == first["run_ids"]["baseline"]


def test_runs_are_named_tagged_and_a_reused_run_shows_what_it_reuses(tracking_args,
                                                                    run_dir_args, store_dir):
    """Run names say what was asked; a stage's own tags, its settings (params) and its
    metrics are on its run, and a run that reuses it copies them and links to it."""
    args = ("+stage=acquire", "ext.toy.n=17")
    first = run(*args, tracking=tracking_args, run_dir=run_dir_args)
    second = run(*args, tracking=tracking_args, run_dir=run_dir_args)
    client = mlflow_client(store_dir)
    computed = client.get_run(first["run_ids"]["acquire"])
    reused = client.get_run(second["run_ids"]["acquire"])
    parent = client.get_run(second["run_ids"]["parent"])
    assert parent.info.run_name == "acquire · ext.toy.n=17 · toy"
    assert computed.data.tags["size"] == reused.data.tags["size"] == "17"
    assert parent.data.tags["size"] == "17" and parent.data.tags["choice.pipeline"] == "toy"
    assert computed.data.params["ext.toy.n"] == "17"
    assert reused.data.metrics["n"] == computed.data.metrics["n"] == 17.0
    assert reused.data.tags["reused_from"] == computed.info.run_id
    assert computed.info.run_id in reused.data.tags["reused_from_url"]
