"""The judgement of a composed config's ``hydra`` node against the project's own.

The node must equal the project's own, composed without any user input, except for a few plain
settings (run and sweep dirs, the launcher's parameters, verbosity); the launcher must be an
allowlisted one; the config sources are robodiag's, its plugins' and one ``--config-dir``; each
chosen option is a real, plain one; run, sweep and job dirs stay where they belong.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from robodiag import launcher_ray
from robodiag.errors import ConfigError
from robodiag.hydra_runtime import config_repository
from robodiag.plain import PLAIN_NAME, PLAIN_PACKAGE, quote, sanitise, scan_callables

#: Launchers a run may use, with the class each must name.
LAUNCHERS = {
    "basic": "hydra._internal.core_plugins.basic_launcher.BasicLauncher",
    "joblib": "hydra_plugins.hydra_joblib_launcher.joblib_launcher.JoblibLauncher",
    "ray": "hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher",
}


#: Parts of the composed ``hydra`` node a user may change (dotted prefixes). Everything else
#: must equal the project's own. ``overrides``, ``job.override_dirname`` and
#: ``runtime.choices`` are Hydra's record of what was asked (the choices are judged on their
#: own, and so are the launcher and the config sources).
HYDRA_FREE = (
    "run.dir", "sweep.dir", "sweep.subdir", "job.chdir", "verbose", "overrides",
    "runtime.choices", "job.override_dirname", "launcher",
)


#: Interpolations a sweep subdir may use (each job's own number or overrides).
SUBDIR_INTERPOLATIONS = ("${hydra.job.num}", "${hydra.job.override_dirname}")


def container(node: Any) -> Any:
    from omegaconf import OmegaConf

    return OmegaConf.to_container(node, resolve=False)


def _differences(mine: Any, ours: Any, path: str = "") -> Iterator[str]:
    if isinstance(mine, dict) and isinstance(ours, dict):
        for key in sorted(set(mine) | set(ours), key=str):
            sub = f"{path}.{key}" if path else str(key)
            if key not in mine or key not in ours:
                yield sub
            else:
                yield from _differences(mine[key], ours[key], sub)
    elif mine != ours:
        yield path or "hydra"


def _free(path: str) -> bool:
    return any(path == p or path.startswith(p + ".") for p in HYDRA_FREE)


def judge_hydra(mine: dict[str, Any], ours: dict[str, Any], config_dir: str | None,
                 overrides: Sequence[Any]) -> None:
    """The composed ``hydra`` node is the project's own but for a few plain settings.

    ``hydra.overrides`` must be exactly what Hydra records of the judged command line: each
    sweep job is composed later from it, so a preset list would reach Hydra unjudged.
    """
    asked = {"hydra": [o.input_line for o in overrides if o.is_hydra_override()],
             "task": [o.input_line for o in overrides if not o.is_hydra_override()]}
    if mine.get("overrides") != asked:
        raise ConfigError("setting 'hydra.overrides' is refused: it is Hydra's record of the "
                          "command line, which each sweep job is composed from")
    verbose = mine.get("verbose")
    if not (isinstance(verbose, (bool, str)) or (
            isinstance(verbose, list) and all(isinstance(v, str) for v in verbose))):
        raise ConfigError(f"hydra.verbose={verbose!r}: use true, false, a logger name or a list "
                          "of logger names")
    changed = [p for p in _differences(mine, ours)
               if not _free(p) and not p.startswith("runtime.config_sources")]
    if changed:
        origin = f"--config-dir {config_dir} or an override" if config_dir else "an override"
        raise ConfigError(
            f"setting 'hydra.{changed[0]}' (from {origin}) is refused: of Hydra's own config "
            "a run may change "
            "only hydra.run.dir, hydra.sweep.dir, hydra.sweep.subdir, hydra.job.chdir, "
            f"hydra.verbose and the launcher's parameters (hydra/launcher={'|'.join(LAUNCHERS)})")
    sources = list((ours.get("runtime") or {}).get("config_sources") or [])
    if config_dir is not None:
        sources.insert(-1, {"path": os.path.abspath(config_dir), "schema": "file",
                            "provider": "command-line"})
    if (mine.get("runtime") or {}).get("config_sources") != sources:
        raise ConfigError("hydra.runtime.config_sources is refused: configs come from robodiag, "
                          "its plugins and one --config-dir")
    launcher = mine.get("launcher") or {}
    reference = ours.get("launcher") or {}
    extra = sorted(set(launcher) - set(reference))
    if launcher.get("_target_") != reference.get("_target_") or extra:
        raise ConfigError("hydra.launcher is refused: use "
                          f"hydra/launcher={'|'.join(LAUNCHERS)} and "
                          f"its own parameters{' (not ' + ', '.join(extra) + ')' if extra else ''}")
    scan_callables({k: v for k, v in launcher.items() if k != "_target_"}, "hydra.launcher")
    launcher_ray.check_settings(launcher)
    subdir = str((mine.get("sweep") or {}).get("subdir", ""))
    plain = subdir
    for allowed in SUBDIR_INTERPOLATIONS:
        plain = plain.replace(allowed, "x")
    if os.path.isabs(plain) or ".." in Path(plain).parts or "$" in plain:
        raise ConfigError(f"hydra.sweep.subdir={subdir!r} is refused: it must stay inside "
                          "hydra.sweep.dir (a relative path without '..'; interpolations: "
                          f"{', '.join(SUBDIR_INTERPOLATIONS)})")


def judge_choices(hydra_node: dict[str, Any]) -> None:
    """Every recorded choice is a plain name and a real option of an existing group: no
    ``../`` path, no package into Hydra's own config, and none made up with
    ``+hydra.runtime.choices.x=...`` (choices become the runs' ``choice.*`` tags)."""
    repository = config_repository()
    choices = (hydra_node.get("runtime") or {}).get("choices") or {}
    for group, option in choices.items():
        path, _, package = str(group).partition("@")
        if package and not PLAIN_PACKAGE.match(package) or package.split(".")[
                package.startswith("_global_.")] == "hydra":
            raise ConfigError(f"config choice '{group}={option}' is refused: a package is a "
                              "plain dotted name outside Hydra's own config")
        if not all(PLAIN_NAME.match(p) for p in path.split("/")) or (
                option is not None and not PLAIN_NAME.match(str(option))):
            raise ConfigError(f"config choice '{group}={option}' is refused: groups and options "
                              "are plain names ([A-Za-z0-9_-]); put your own configs in a "
                              "--config-dir")
        # a plain name: the config <group>/<option> exists, as it is listed among the options
        if option is not None and not repository.config_exists(f"{path}/{option}"):
            raise ConfigError(f"config choice '{group}={option}' is refused: it is not an option "
                              "of a config group")


def check_dir(value: Any, setting: str) -> str:
    """The resolved text of a run or sweep dir: not empty (Hydra would write into the working
    directory without saying so)."""
    text = "" if value is None else str(value)
    if not text.strip():
        example = f"{setting}=outputs/{'multirun' if 'sweep' in setting else 'runs'}/mine"
        raise ConfigError(f"{setting} is empty: a run needs a directory of its own (e.g. "
                          f"{example}); Hydra would write into the working directory")
    return text


def resolved(cfg: Any, key: str) -> Any:
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    try:
        return OmegaConf.select(cfg, key, throw_on_missing=True)
    except OmegaConfBaseException as exc:
        raise ConfigError(f"{key} cannot be resolved ({sanitise(str(exc), 120)}); "
                          "give a plain path") from None


def check_subdir(cfg: Any, sweep_dir: str) -> str:
    """A job's resolved sweep subdir stays inside the sweep dir: relative, no '..'. Returns
    it."""
    subdir = resolved(cfg, "hydra.sweep.subdir")
    text = "" if subdir is None else str(subdir)
    parts = Path(text).parts
    inside = os.path.normpath(os.path.join(sweep_dir, text))
    if (not text.strip() or os.path.isabs(text) or ".." in parts
            or not inside.startswith(os.path.normpath(sweep_dir) + os.sep)):
        raise ConfigError(f"hydra.sweep.subdir of job {cfg.hydra.job.num} resolves to "
                          f"{quote(text, 80)}, outside hydra.sweep.dir: a job's dir is a relative "
                          "path without '..' (check the values that "
                          "${hydra.job.override_dirname} puts in it)")
    return text
