"""The Hydra application: compose, validate, run the pipeline, return the summary."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import hydra
from omegaconf import DictConfig

from robodiag.paths import conf_dir
from robodiag.schema import register_configs

register_configs()

_last_summary: dict[str, Any] | None = None

#: Set by the CLI: report robodiag errors here and exit, so Hydra adds no lines of its own.
cli_mode = False


def _task(cfg: DictConfig) -> dict[str, Any]:
    """Hydra task function: one pipeline execution for one composed config."""
    global _last_summary
    from hydra.core.hydra_config import HydraConfig
    from omegaconf.errors import OmegaConfBaseException

    from robodiag.errors import ConfigError, RobodiagError
    from robodiag.runner import Runner
    from robodiag.validate import check_config

    try:
        try:
            check_config(cfg)
            hydra_cfg = HydraConfig.get()
            runner = Runner(cfg, Path(hydra_cfg.runtime.output_dir),
                            multirun=str(hydra_cfg.mode) == "RunMode.MULTIRUN",
                            job=str(hydra_cfg.job.get("num", "")),
                            choices=dict(hydra_cfg.runtime.choices),
                            overrides=list(hydra_cfg.overrides.task))
        except OmegaConfBaseException as exc:  # e.g. a broken interpolation in the config
            raise ConfigError(" ".join(str(exc).split())) from None
        summary = runner.execute()
    except RobodiagError as exc:
        if not cli_mode:
            raise
        from robodiag.cli import report

        raise SystemExit(report(exc)) from None
    except BrokenPipeError:  # the reader went away (`... | head`), as the CLI handles it,
        if not cli_mode:  # before Hydra adds a line of its own
            raise
        from robodiag.cli import reader_gone

        raise SystemExit(reader_gone()) from None
    _last_summary = summary
    return summary


hydra_entry = hydra.main(version_base="1.3", config_path=str(conf_dir()), config_name="config")(
    _task
)


def run_judged(inv: Any, cfg: DictConfig) -> None:
    """Run one job on `cfg`, the config :func:`robodiag.guard.judge` composed and judged, the
    way ``@hydra.main`` runs one (``Hydra.run``): its logging set-up, callbacks, run dir and job
    runtime. Nothing is composed again, so the run gets exactly the config that was judged.
    """
    import logging

    import hydra._internal.hydra as hydra_module
    from hydra._internal.callbacks import Callbacks
    from hydra.core.utils import configure_log, run_job
    from hydra.types import HydraContext, RunMode
    from omegaconf import open_dict, read_write

    from robodiag.guard import hydra_session

    with read_write(cfg.hydra), open_dict(cfg.hydra):  # as Hydra records a run it composed
        cfg.hydra.mode = RunMode.RUN
        cfg.hydra.overrides.hydra.append("hydra.mode=RUN")
    with hydra_session(inv) as hydra:
        configure_log(cfg.hydra.hydra_logging, cfg.hydra.verbose)
        # what Hydra.run's compose_config logs with hydra.verbose (it composes for the listing
        # only; the run keeps `cfg`)
        hydra_module.log = logging.getLogger(hydra_module.__name__)
        hydra._print_debug_info("config", [*inv.overrides, "hydra.mode=RUN"], RunMode.RUN)
        callbacks = Callbacks(cfg)
        callbacks.on_run_start(config=cfg, config_name="config")
        done = run_job(hydra_context=HydraContext(config_loader=hydra.config_loader,
                                                  callbacks=callbacks),
                       task_function=_task, config=cfg, job_dir_key="hydra.run.dir",
                       job_subdir_key=None, configure_logging=True)
        callbacks.on_run_end(config=cfg, config_name="config", job_return=done)
        _ = done.return_value  # raises the task's exception, as Hydra.run does


def run_judged_sweep(inv: Any, sweep: Any) -> None:
    """Run a sweep the way ``@hydra.main`` runs one (``Hydra.multirun``: its logging set-up,
    callbacks, sweeper and launcher), on the configs :func:`robodiag.guard.judge` composed and
    judged (a :class:`robodiag.guard.JudgedSweep`). The sweeper and the launcher get each job's
    config from :class:`robodiag.guard.JudgedConfigLoader`: nothing is composed again.
    """
    import logging

    import hydra._internal.hydra as hydra_module
    from hydra._internal.callbacks import Callbacks
    from hydra.core.plugins import Plugins
    from hydra.core.utils import configure_log
    from hydra.types import HydraContext, RunMode
    from omegaconf import OmegaConf

    from robodiag.guard import JudgedConfigLoader, hydra_session

    master = sweep.master
    with hydra_session(inv) as hydra:
        configure_log(master.hydra.hydra_logging, master.hydra.verbose)
        hydra_module.log = logging.getLogger(hydra_module.__name__)
        hydra._print_debug_info("config", [*inv.overrides, "hydra.mode=MULTIRUN"],
                                RunMode.MULTIRUN)
        callbacks = Callbacks(master)
        callbacks.on_multirun_start(config=master, config_name="config")
        loader = JudgedConfigLoader(hydra.config_loader, sweep.jobs)
        sweeper = Plugins.instance().instantiate_sweeper(
            config=master, task_function=_task,
            hydra_context=HydraContext(config_loader=loader, callbacks=callbacks))
        task_overrides = OmegaConf.to_container(master.hydra.overrides.task, resolve=False)
        sweeper.sweep(arguments=task_overrides)
        callbacks.on_multirun_end(config=master, config_name="config")


def run_judged_any(inv: Any, judged: Any) -> None:
    """Run what :func:`robodiag.guard.judge` returned: a sweep's judged jobs, a single run's
    judged config, or (None: a command that runs no job) Hydra's own ``@hydra.main``."""
    from robodiag.guard import JudgedSweep

    if isinstance(judged, JudgedSweep):
        run_judged_sweep(inv, judged)
    elif judged is not None:
        run_judged(inv, judged)
    else:
        hydra_entry()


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
        from robodiag.cli import full_errors

        with full_errors():
            run_judged_any(invocation, judged)  # None: a sweep without -m, Hydra says why
    except (HydraException, OmegaConfBaseException) as exc:
        raise ConfigError(hydra_error_line(exc)) from None
    finally:
        sys.argv = saved
    if _last_summary is None:
        raise RuntimeError("robodiag.run: the run produced no summary")
    return _last_summary
