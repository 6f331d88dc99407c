"""A sweep is judged at little more than the cost of one run: the jobs that choose the same
config-group options share one defaults list and its merged configs, and a check runs once
for equal settings. Every job's config is still the one Hydra's own composition gives."""

from __future__ import annotations

from typing import Any

import pytest
from omegaconf import OmegaConf, open_dict, read_write

from robodiag import hydra_runtime
from robodiag.command_line import parse_argv
from robodiag.errors import ConfigError
from robodiag.guard import judge
from robodiag.validate import Judgements, digest

ROBOT = ["+robot=beagle2", "+stage=detect", "tracking=none"]

SWEEPS = {
    "values": [*ROBOT, "quiet=true,false", "schedule.work_hours=10,20.5"],
    "group choices": ["+robot=beagle2,delta_drv90l", "+stage=detect", "tracking=none"],
    "mixed": ["+robot=beagle2,uci_lp1", "+stage=detect", "tracking=none", "quiet=true,false"],
    "additions": [*ROBOT, "+extra_key=1,2", "++ext.note=a,b", "~fail_on_fault"],
    "interpolations": [*ROBOT, "tracking.experiment=${robot.name}_a,b_${stage}",
                       "+ext.note=${robot.name},${tracking.experiment}"],
    "subdir from overrides": [*ROBOT, "hydra.sweep.subdir=${hydra.job.override_dirname}",
                              "hydra.job.config.override_dirname.exclude_keys=[quiet]",
                              "quiet=true,false", "acquire.seed=3,4"],
    "dict values": [*ROBOT, "acquire={seed: 1},{seed: 2, cycles: 3}", "++ext={a: 1},{b: 2}"],
}
#: the cases the default suite composes; the others are slow (each job composed twice)
DEFAULT_CASES = ("mixed", "subdir from overrides")


def _compose_jobs(overrides: list[str], own_too: bool = True
                  ) -> tuple[list[Any], list[Any], int]:
    """Each job's config from Hydra's own ``load_sweep_config``, then the same jobs with the
    defaults shared (robodiag's gate), and how many defaults lists the latter built."""
    from hydra._internal import config_loader_impl
    from hydra.types import RunMode

    built = []
    real = config_loader_impl.create_defaults_list
    with hydra_runtime.strict_booleans(), hydra_runtime.hydra_session(None) as hydra:
        loader = hydra.config_loader
        master = hydra.compose_config(hydra_runtime.PRIMARY_CONFIG,
                                      [*overrides, "hydra.mode=MULTIRUN"],
                                      run_mode=RunMode.MULTIRUN, with_log_configuration=False)
        assert master.hydra.sweep.dir  # resolved, as the gate does: its time is cached
        jobs = hydra_runtime.sweep_jobs(loader, master)
        own = [loader.load_sweep_config(master, job) for job in jobs if own_too]
        config_loader_impl.create_defaults_list = lambda **kw: built.append(1) or real(**kw)
        try:
            with hydra_runtime.shared_defaults(loader):
                shared = [loader.load_sweep_config(master, job) for job in jobs]
        finally:
            config_loader_impl.create_defaults_list = real
    return own, shared, len(built)


@pytest.mark.parametrize("name", [
    name if name in DEFAULT_CASES else pytest.param(name, marks=pytest.mark.slow)
    for name in SWEEPS])
def test_shared_defaults_compose_what_hydra_composes(name: str) -> None:
    own, shared, _ = _compose_jobs(SWEEPS[name])
    assert len(own) == len(shared) >= 2
    for num, (mine, hydras) in enumerate(zip(shared, own, strict=True)):
        assert (OmegaConf.to_container(mine, resolve=False)
                == OmegaConf.to_container(hydras, resolve=False))
        assert OmegaConf.is_struct(mine) and OmegaConf.is_struct(hydras)
        for cfg in (mine, hydras):  # numbered as a launcher numbers them
            with read_write(cfg.hydra), open_dict(cfg.hydra):
                cfg.hydra.job.num = num
        assert mine.hydra.sweep.subdir == hydras.hydra.sweep.subdir
        assert (OmegaConf.to_container(mine, resolve=True)
                == OmegaConf.to_container(hydras, resolve=True))
    containers = [OmegaConf.to_container(c, resolve=False) for c in shared]
    assert len({id(c) for c in shared}) == len(shared)  # each job its own object
    assert len({digest(c) for c in containers}) == len(containers)


def test_a_judged_sweep_runs_what_hydra_composes() -> None:
    # the gate's whole judgement (preflight included) leaves each job's config as Hydra's own
    # load_sweep_config gives it, but for the job label the gate adds
    from robodiag.sweep_report import LABEL_KEY

    judged = judge(parse_argv(["-m", *ROBOT, "hydra.sweep.subdir=${hydra.job.override_dirname}",
                               "quiet=true,false", "acquire.seed=3,4"]))
    with hydra_runtime.strict_booleans(), hydra_runtime.hydra_session(None) as hydra:
        for job, cfg in judged.jobs.items():
            own = hydra.config_loader.load_sweep_config(judged.master, list(job))
            mine = OmegaConf.to_container(cfg, resolve=False)
            assert mine["hydra"]["job"]["env_set"].pop(LABEL_KEY)
            assert mine == OmegaConf.to_container(own, resolve=False)
    dirs = [job.run_dir for job in judged.plan]
    assert [d.rsplit("/", 1)[-1] for d in dirs] == [
        cfg.hydra.job.override_dirname for cfg in judged.jobs.values()]
    assert len(set(dirs)) == 4 and all("acquire.seed=" in d for d in dirs)


def test_jobs_that_choose_the_same_options_build_one_defaults_list() -> None:
    _, _, values = _compose_jobs(SWEEPS["subdir from overrides"], own_too=False)
    _, _, mixed = _compose_jobs(SWEEPS["mixed"], own_too=False)
    assert values == 1  # 4 jobs, one choice of options
    assert mixed == 2  # 4 jobs, two robots


def test_a_shared_config_is_not_changed_by_the_job_made_from_it() -> None:
    own, shared, _ = _compose_jobs([*ROBOT, "quiet=true,false"])
    shared[0].robot.name = "changed"
    assert shared[1].robot.name == own[1].robot.name == "beagle2"


def test_each_job_of_a_judged_sweep_is_checked() -> None:
    # a value only the second job gives, refused by its check, fails the whole sweep
    good = judge(parse_argv(["-m", *ROBOT, "tracking.stale_after_hours=1,2"]))
    assert len(good.jobs) == 2
    with pytest.raises(ConfigError, match="stale_after_hours"):
        judge(parse_argv(["-m", *ROBOT, "tracking=sqlite", "tracking.stale_after_hours=1,-1"]))


def test_judgements_run_a_check_once_per_equal_settings() -> None:
    runs: list[Any] = []
    judgements = Judgements()
    for reads in ({"a": 1, "b": [1, 2]}, {"b": [1, 2], "a": 1}, {"a": 1.0, "b": [1, 2]},
                  {"a": True, "b": [1, 2]}, {"a": "1", "b": [1, 2]}):
        judgements.once("check", reads, lambda r=reads: runs.append(r))
    assert len(runs) == 4  # key order does not matter; 1, 1.0, True and '1' differ
    judgements.once("another", {"a": 1, "b": [1, 2]}, lambda: runs.append("another"))
    assert runs[-1] == "another"


def test_a_failed_check_is_not_recorded() -> None:
    judgements = Judgements()

    def fail() -> None:
        raise ConfigError("bad")

    for _ in range(2):
        with pytest.raises(ConfigError):
            judgements.once("check", {"a": 1}, fail)
