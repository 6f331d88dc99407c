"""The Hydra application: compose, validate, run the pipeline, return the summary."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, cast

import hydra
from omegaconf import DictConfig

from robodiag.hydra_runtime import VERSION_BASE, register_configs
from robodiag.paths import conf_dir

register_configs()

_last_summary: dict[str, Any] | None = None

#: Set by the CLI: report robodiag errors here and exit, so Hydra adds no lines of its own.
cli_mode = False
#: True while this process runs configs the gate judged (robodiag.guard): their checks ran.
_judged = False


def _task(cfg: DictConfig) -> dict[str, Any]:
    """Hydra task function: one pipeline execution for one composed config. A sweep's job
    says which it is at the start of every line it prints (its label from the gate)."""
    global _last_summary
    from hydra.core.hydra_config import HydraConfig

    from robodiag.sweep_report import LABEL_KEY, labelled_output

    hydra_cfg = cast(DictConfig, HydraConfig.get())  # typed as its schema, it is the node
    multirun = str(hydra_cfg.mode) == "RunMode.MULTIRUN"
    label = hydra_cfg.job.env_set.get(LABEL_KEY) if multirun else None
    with labelled_output(label):
        summary = _execute(cfg, hydra_cfg, multirun, None if label else str(
            hydra_cfg.job.get("num", "")))
    _last_summary = summary
    return summary


def _execute(cfg: DictConfig, hydra_cfg: Any, multirun: bool, job: str | None
             ) -> dict[str, Any]:
    """Check `cfg` and run its pipeline; in CLI mode a robodiag error ends the job with its
    one line (robodiag.exits)."""
    from omegaconf.errors import OmegaConfBaseException

    from robodiag.errors import ConfigError, RobodiagError
    from robodiag.runner import Runner
    from robodiag.stage_keys import key_groups
    from robodiag.validate import check_components, check_config

    try:
        try:
            if not _judged:  # e.g. a sweep job in a worker process of its own
                check_config(cfg)
            # a judged config's planned stages passed their own checks in the gate's preflight
            runner = Runner(cfg, Path(hydra_cfg.runtime.output_dir), multirun=multirun,
                            job=job, choices=dict(hydra_cfg.runtime.choices),
                            overrides=list(hydra_cfg.overrides.task), checked=_judged)
            if not _judged:
                check_components(cfg, key_groups(k for ps in runner.order
                                                 for k in ps.definition.config))
        except OmegaConfBaseException as exc:  # e.g. a broken interpolation in the config
            raise ConfigError(" ".join(str(exc).split())) from None
        return runner.execute()
    except RobodiagError as exc:
        if not cli_mode:
            raise
        from robodiag.exits import report

        raise SystemExit(report(exc)) from None
    except BrokenPipeError:  # the reader went away (`... | head`), as the CLI handles it,
        if not cli_mode:  # before Hydra adds a line of its own
            raise
        from robodiag.exits import reader_gone

        raise SystemExit(reader_gone()) from None


hydra_entry = hydra.main(version_base=VERSION_BASE, config_path=str(conf_dir()),
                         config_name="config")(_task)


def run_judged_any(inv: Any, judged: Any) -> None:
    """Run what :func:`robodiag.guard.judge` returned, as it is (nothing is composed again): a
    sweep's judged jobs (its launcher gets each job's config from
    :class:`robodiag.guard.JudgedConfigLoader`), a single run's judged config, or (None: a
    command that runs no job) Hydra's own ``@hydra.main``."""
    global _judged
    from robodiag.guard import JudgedConfigLoader, JudgedSweep
    from robodiag.hydra_runtime import run_job, run_sweep

    if judged is None:
        hydra_entry()
        return
    _judged = True
    try:
        if isinstance(judged, JudgedSweep):
            run_sweep(inv.config_dir, inv.overrides, judged.master, _task,
                      loader=lambda inner: JudgedConfigLoader(inner, judged.jobs))
        else:
            run_job(inv.config_dir, inv.overrides, judged, _task)
    finally:
        _judged = False


def run_overrides(overrides: list[str]) -> dict[str, Any]:
    """Run like the CLI with `overrides` (no `-m`); return the summary.

    Bad input raises the same one-line `BadInput` (`ConfigError`, `DataError`) that the CLI
    prints, through the same gate (robodiag.guard).
    """
    global _last_summary
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from robodiag.errors import ConfigError
    from robodiag.guard import hydra_error_line, judge, parse_argv

    invocation = parse_argv(overrides)
    if invocation.multirun or invocation.flags or invocation.help:
        raise ConfigError("robodiag.run takes overrides only (no -m, --cfg, --help); use the "
                          "command line for those")
    judged = judge(invocation)
    _last_summary = None
    saved = sys.argv
    sys.argv = ["robodiag", *invocation.argv()]
    try:
        from robodiag.exits import full_errors

        with full_errors():
            run_judged_any(invocation, judged)  # None: a sweep without -m, Hydra says why
    except (HydraException, OmegaConfBaseException) as exc:
        raise ConfigError(hydra_error_line(exc)) from None
    finally:
        sys.argv = saved
    if _last_summary is None:
        raise RuntimeError("robodiag.run: the run produced no summary")
    return _last_summary
