"""A stage's fingerprint covers the settings it reads, sub-keys included: a setting it does not
read reuses its result, one it reads recomputes it."""

from __future__ import annotations

from pathlib import Path

import pytest
import toy_plugins  # noqa: F401  (registers the toy plugins)
from omegaconf import OmegaConf

import robodiag
from robodiag.errors import PipelineError
from robodiag.fingerprint import fingerprint
from robodiag.registry import StageDef, stage
from robodiag.stage_keys import check_declared, select_keys, select_plain

CONF = str(Path(__file__).resolve().parent / "conf")
seen: list[dict] = []


@stage("toy_keys.scale", needs={"numbers": "numbers"}, makes={"doubled": "numbers"},
       config=("ext.toy.limit", "schedule.work_hours"))
def scale(inputs, cfg, ctx):
    """Scales the numbers by ext.toy.limit (test stage reading two sub-keys)."""
    seen.append(OmegaConf.to_container(cfg))
    values = inputs["numbers"]["values"] * cfg.ext.toy.limit + cfg.schedule.work_hours
    return {"doubled": {"values": values, "n": int(values.size)}}


def run(*overrides: str, tracking: list[str], run_dir: list[str]) -> dict:
    return robodiag.run(["--config-dir", CONF, "+robot=toy", "+stage=baseline",
                         "pipeline.stages.baseline=toy_keys.scale", "ext.toy.n=5",
                         "schedule.work_hours=2.0", *tracking, *run_dir, *overrides])


def test_a_stage_sees_and_fingerprints_only_the_sub_keys_it_declares(tracking_args,
                                                                     run_dir_args):
    seen.clear()
    first = run("ext.toy.limit=30", "+ext.toy.note=a", tracking=tracking_args,
                run_dir=run_dir_args)
    assert seen == [{"ext": {"toy": {"limit": 30.0}}, "schedule": {"work_hours": 2.0}}]
    # a sibling setting it does not read: toy.make (which reads all of ext) runs again and
    # makes the same numbers; the scaling stage is reused
    second = run("ext.toy.limit=30", "+ext.toy.note=b", "schedule.health_every_work_hours=9",
                 tracking=tracking_args, run_dir=run_dir_args)
    assert second["stages"]["acquire"]["reused"] is False
    assert second["stages"]["baseline"]["reused"] is True and len(seen) == 1
    assert (second["stages"]["baseline"]["fingerprint"]
            == first["stages"]["baseline"]["fingerprint"])
    # a setting it reads
    third = run("ext.toy.limit=31", "+ext.toy.note=b", tracking=tracking_args,
                run_dir=run_dir_args)
    assert third["stages"]["baseline"]["reused"] is False and len(seen) == 2
    assert (third["stages"]["baseline"]["fingerprint"]
            != first["stages"]["baseline"]["fingerprint"])


def test_whole_groups_select_as_before_and_absent_sub_keys_are_left_out():
    cfg = OmegaConf.create({"robot": {"name": "r", "unit": "u"}, "acquire": {
        "cycles": 4, "seed": 1, "evaluation": {"task": None, "original": 3}}})
    picked = select_keys(cfg, ["robot", "acquire.seed", "acquire.evaluation.task",
                               "acquire.seed.deeper", "acquire.absent", "absent.key"])
    assert OmegaConf.to_container(picked) == {
        "robot": {"name": "r", "unit": "u"}, "acquire": {"seed": 1, "evaluation": {"task": None}}}
    assert select_keys(cfg, ["acquire", "robot"]) == OmegaConf.masked_copy(cfg, ["acquire",
                                                                                 "robot"])
    assert OmegaConf.to_container(select_keys(cfg, ["acquire", "acquire.seed"])) == {
        "acquire": OmegaConf.to_container(cfg.acquire)}  # the whole group wins


def test_plain_selection_picks_what_select_keys_picks_in_its_order():
    plain = {"robot": {"name": "r", "unit": "u"}, "ext": [1, 2], "acquire": {
        "cycles": 4, "seed": 1, "evaluation": {"task": None, "original": 3, "current": 2}}}
    cfg = OmegaConf.create(plain)
    for keys in (["robot", "acquire.seed", "acquire.evaluation.task", "acquire.seed.deeper",
                  "acquire.absent", "absent.key"], ["acquire", "acquire.seed"],
                 ["acquire.evaluation.current", "acquire.evaluation.original", "robot.unit"],
                 ["ext", "ext.sub"], ["ext.sub"], []):
        picked = select_plain(plain, keys)
        expected = OmegaConf.to_container(select_keys(cfg, keys))
        assert picked == expected
        assert list(picked) == list(expected)  # the config's order, not the keys'
        assert all(list(picked[k]) == list(expected[k]) for k in picked
                   if isinstance(picked[k], dict))


def test_a_sub_key_that_is_no_setting_of_its_group_names_the_plugin():
    def fn(inputs, cfg, ctx):
        return {}

    typo = StageDef(name="toy_keys.typo", fn=fn, config=("robot", "schedule.work_hour"))
    with pytest.raises(PipelineError, match=r"stage plugin 'toy_keys.typo' declares config "
                                            r"key 'schedule.work_hour'"):
        check_declared([typo])
    check_declared([StageDef(name="toy_keys.fine", fn=fn,
                             config=("schedule.work_hours", "ext.toy.anything"))])


@pytest.fixture(scope="module")
def delta() -> dict:
    from robodiag.testing import compose

    return OmegaConf.to_container(compose(["+robot=delta_drv90l"]), resolve=True)


def _stage_fingerprint(name: str, resolved: dict, **changes) -> str:
    """The fingerprint the runner gives stage `name` for the resolved config with `changes`
    (``acquire__seed=3`` sets ``acquire.seed``); no inputs (the diagnostic stages have none)."""
    import copy

    from robodiag.registry import get_stage

    values = copy.deepcopy(resolved)
    for key, value in changes.items():
        *parents, last = key.split("__")
        node = values
        for part in parents:
            node = node[part]
        assert last in node, key
        node[last] = value
    picked = select_keys(OmegaConf.create(values), get_stage(name).config)
    return fingerprint(name, OmegaConf.to_container(picked), {})


@pytest.mark.parametrize("name", ["sim.acquire_diagnostic", "sim.acquire_diagnostic_current"])
def test_the_diagnostic_operations_do_not_depend_on_the_cycle_counts(name, delta):
    """What the runner hashes for the diagnostic stages: the same for other cycle counts of
    the detection recordings, another for a setting of the operations."""
    base = _stage_fingerprint(name, delta)
    assert _stage_fingerprint(name, delta, acquire__cycles=9,
                              acquire__reference_cycles=12, acquire__max_memory_gb=3.0) == base
    read = {"sim.acquire_diagnostic": "acquire__diagnostic__operations",
            "sim.acquire_diagnostic_current": "acquire__diagnostic__current"}[name]
    assert _stage_fingerprint(name, delta, **{read: 7}) != base
    assert _stage_fingerprint(name, delta, acquire__seed=3) != base
    assert _stage_fingerprint(name, delta, acquire__start_min=90.0) != base
