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
            runner = Runner(cfg, Path(HydraConfig.get().runtime.output_dir))
        except OmegaConfBaseException as exc:  # e.g. a broken interpolation in the config
            raise ConfigError(" ".join(str(exc).split())) from None
        summary = runner.execute()
    except RobodiagError as exc:
        if not cli_mode:
            raise
        from robodiag.cli import report

        raise SystemExit(report(exc)) from None
    _last_summary = summary
    return summary


hydra_entry = hydra.main(version_base="1.3", config_path=str(conf_dir()), config_name="config")(
    _task
)


def run_overrides(overrides: list[str]) -> dict[str, Any]:
    """Run like the CLI with `overrides` (no `-m`); return the summary; raise on bad input."""
    global _last_summary
    from robodiag.validate import check_argv

    check_argv(overrides)
    _last_summary = None
    saved = sys.argv
    sys.argv = ["robodiag", *overrides]
    try:
        from robodiag.cli import full_errors

        with full_errors():
            hydra_entry()
    finally:
        sys.argv = saved
    if _last_summary is None:
        raise RuntimeError("robodiag.run: the run produced no summary")
    return _last_summary
