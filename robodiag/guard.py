"""The gate in front of Hydra: parse the command line, compose, judge the result, then run.

Hydra imports and calls what a config names in ``hydra.callbacks``, ``hydra.job_logging``
(``()`` factories), the launcher and the sweeper, and it unpickles ``--experimental-rerun``
files. A list of forbidden inputs always misses a route, so robodiag judges the *composed*
result instead (docs/security.md):

1. robodiag parses the flags itself (exact names only, no abbreviations) and hands Hydra a
   canonical command line; ``-cp``, ``-cn``, ``--experimental-rerun`` and shell completion are
   refused.
2. Every option name, on the command line and in the defaults lists of a ``--config-dir``, is
   made of ``[A-Za-z0-9_-]``; ``--config-dir`` files are read as strict YAML first (UTF-8, no
   duplicate keys, no alias bombs, nothing that resolves outside the config dir), so composing
   them cannot hang, crash or read another file.
3. The config is composed with Hydra's own loader and the same search path and overrides: a
   single run's config, or a sweep's multirun config and every one of its jobs, as Hydra's
   sweeper lists them. Its ``hydra`` node must equal the project's own, composed without any
   user input, except for a few plain settings (run and sweep dirs, the launcher's
   parameters, verbosity); the launcher must be an allowlisted one; the run dir, the sweep
   dir and each job's resolved dir must be where they belong. No ``_target_``-like or ``()``
   key may appear anywhere else, every chosen option must be a plain name, and a boolean is
   true or false.

Then the judged configs run as they are, never composed again
(:func:`robodiag.app.run_judged_any`): a sweep's sweeper and launcher get each job's judged
config from :class:`JudgedConfigLoader`. Only commands that run no job (``--cfg``, ``--info``,
``--help``) go through ``@hydra.main``. Error lines quote at most a short token of a value
(robodiag.plain).

The steps live in their own modules: the command line (robodiag.command_line), the config dir
(robodiag.config_dir), the overrides (robodiag.overrides), the ``hydra`` node
(robodiag.hydra_node); Hydra itself is set up and run by robodiag.hydra_runtime, the one module
that uses Hydra's internals.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

from robodiag import launcher_ray
from robodiag.command_line import Invocation
from robodiag.command_line import parse_argv as parse_argv  # the gate's entry, with judge
from robodiag.config_dir import check_config_dir
from robodiag.errors import ConfigError
from robodiag.hydra_node import (
    LAUNCHERS,
    check_dir,
    check_subdir,
    container,
    judge_choices,
    judge_hydra,
    resolved,
)
from robodiag.hydra_runtime import compose, compose_hydra, compose_sweep, without_hydra
from robodiag.overrides import (
    MAX_SWEEP_COMPOSES,
    check_override_names,
    hydra_error_line,
    launcher_choice,
    parse_overrides,
    sweep_variants,
)
from robodiag.plain import sanitise, scan_callables
from robodiag.sweep_report import LABEL_KEY, SweepJob, job_labels

if TYPE_CHECKING:
    from robodiag.validate import Judgements


def _preflight(cfg: Any, judgements: Judgements | None = None,
               plain: dict[str, Any] | None = None) -> None:
    """Judge the settings of the run before Hydra makes a run dir: what the task would judge
    first (schema, registry, every planned stage's own check), so bad values fail at once.

    With `judgements` (a sweep's), each check runs once for equal settings: the plan once per
    pipeline and stage, each planned stage's check once per equal settings of the keys it
    reads, each component once per equal parameters (robodiag.validate.Judgements).
    `plain`: the config without its ``hydra`` node as plain containers, unresolved."""
    from hydra.core.hydra_config import HydraConfig

    from robodiag.validate import Judgements

    judgements = judgements or Judgements()
    HydraConfig.instance().set_config(cfg)
    with without_hydra(cfg) as task:
        _judge_task(task, judgements, plain)


def _judge_task(task: Any, judgements: Judgements, plain: dict[str, Any] | None = None
                ) -> None:
    """The preflight's checks of the task's config (:func:`_preflight`)."""
    from omegaconf import DictConfig, OmegaConf, open_dict

    from robodiag.runner import Runner
    from robodiag.stage_keys import key_groups
    from robodiag.tracking import check_settings
    from robodiag.validate import check_components, check_config, digest, plain_dict

    with open_dict(task):
        check_config(task, judgements, plain)
    if isinstance(task.get("tracking"), DictConfig):
        judgements.once("tracking", OmegaConf.to_container(task.tracking, resolve=True),
                        lambda: check_settings(task.tracking))
    if task.get("stage"):
        resolved = plain_dict(task, resolve=True)
        plan_key = digest((resolved.get("pipeline"), resolved["stage"]))
        order = judgements.plans.get(plan_key)
        planned_now = order is None
        if order is None:  # the Runner plans and runs every planned stage's own check
            order = judgements.plans[plan_key] = Runner(task, Path("."),
                                                        resolved=resolved).order
        for ps in order:
            if planned_now:
                judgements.passed(f"stage:{ps.name}", _reads(resolved, ps))
            elif ps.definition.check is not None:
                reads = _reads(resolved, ps)
                judgements.once(f"stage:{ps.name}", reads,
                                partial(_check_stage, ps.definition.check, reads))
        check_components(task, key_groups(k for ps in order for k in ps.definition.config),
                         judgements)


def _check_stage(check: Callable[[Any], Any], reads: dict[str, Any]) -> None:
    from omegaconf import OmegaConf

    check(OmegaConf.create(reads))


def _reads(resolved: dict[str, Any], planned: Any) -> dict[str, Any]:
    """The resolved settings a planned stage's check reads, whole groups or dotted sub-keys
    (as robodiag.runner gives them, :func:`robodiag.stage_keys.select_plain`)."""
    from robodiag.stage_keys import select_plain

    return select_plain(resolved, planned.definition.config)


def _reference(launcher: str, multirun: bool, mode: str | None = None) -> dict[str, Any]:
    """The project's own ``hydra`` node with `launcher` (and ``hydra.mode``, as Hydra sets it
    for a sweep), composed without any user input."""
    overrides = [f"hydra/launcher={launcher}", *([f"hydra.mode={mode}"] if mode else [])]
    node = container(compose_hydra(overrides, multirun))
    if (node.get("launcher") or {}).get("_target_") != LAUNCHERS[launcher]:
        raise ConfigError(f"hydra/launcher={launcher} does not name its own launcher class; "
                          "reinstall robodiag")
    return node


@dataclass
class JudgedSweep:
    """A sweep the gate composed and judged: its multirun config, each job's config keyed by
    the job's overrides (as Hydra's sweeper lists them), and each job's number, label and
    run dir, in order."""

    master: Any
    jobs: dict[tuple[str, ...], Any]
    plan: list[SweepJob] = field(default_factory=list)
    sweep_dir: str = ""


class JudgedConfigLoader:
    """Hydra's config loader for a judged sweep: a job's config is the one the gate judged.

    Hydra's sweeper and launchers (basic, joblib) ask ``load_sweep_config`` for each job; the
    answer is a copy of the judged config, never a new composition, so a config file rewritten
    after the judgement does not reach a job. A job the gate did not judge is refused.
    """

    def __init__(self, inner: Any, jobs: dict[tuple[str, ...], Any]) -> None:
        self._inner = inner
        self._jobs = jobs

    def load_sweep_config(self, master_config: Any, sweep_overrides: list[str]) -> Any:
        import copy

        from omegaconf import OmegaConf

        judged = self._jobs.get(tuple(sweep_overrides))
        if judged is None:
            raise ConfigError(f"sweep job {' '.join(sweep_overrides)!r} was not judged by the "
                              "gate; run the sweep from the command line as written")
        cfg = copy.deepcopy(judged)
        OmegaConf.copy_cache(from_config=judged, to_config=cfg)
        return cfg

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_"):  # pickling (joblib's workers) looks up dunders first
            raise AttributeError(name)
        return getattr(self._inner, name)


def _judged_check(inv: Invocation, launcher: str, reference: dict[str, Any]) -> Callable:
    """``check(node, overrides)``: judge one composed config (module doc, step 3)."""

    from robodiag.validate import Judgements

    judgements = Judgements()  # what one job passed, another job with equal settings passes

    def check(node: Any, overrides: Sequence[Any], preflight: bool = True) -> None:
        cfg = container(node)
        hydra_node = cfg.pop("hydra", {}) or {}
        choices = (hydra_node.get("runtime") or {}).get("choices") or {}
        judgements.once("choices", choices, lambda: judge_choices(hydra_node))
        scan_callables(cfg)
        chosen = ((hydra_node.get("runtime") or {}).get("choices") or {}).get("hydra/launcher")
        if chosen != launcher:
            raise ConfigError(f"hydra/launcher={chosen} (from a config file) is refused: choose "
                              "the launcher on the command line "
                              f"(hydra/launcher={'|'.join(LAUNCHERS)})")
        judge_hydra(hydra_node, reference, inv.config_dir, overrides)
        if preflight and inv.runs_jobs:
            _preflight(node, judgements, cfg)  # cfg: the node's, without `hydra` (popped)

    return check


def _judge_sweep(inv: Invocation, check: Callable) -> JudgedSweep:
    """Compose the sweep as Hydra's multirun does, then every job as its sweeper and launcher
    would (the same overrides, in the same order), judging each."""
    from omegaconf import MISSING, OmegaConf, open_dict, read_write

    overrides = [*inv.overrides, "hydra.mode=MULTIRUN"]
    sweep_dir = ""
    count = 0
    dirs: list[str] = []

    def on_master(master: Any) -> None:
        nonlocal sweep_dir
        check(master, parse_overrides(overrides), preflight=False)  # its jobs are checked
        sweep_dir = check_dir(resolved(master, "hydra.sweep.dir"), "hydra.sweep.dir")

    def on_count(jobs: int) -> None:
        if jobs > MAX_SWEEP_COMPOSES:
            raise ConfigError(f"a sweep of {jobs} jobs is more than robodiag judges "
                              f"({MAX_SWEEP_COMPOSES}); split it into several commands")

    def on_job(cfg: Any, job_overrides: list[str]) -> None:
        nonlocal count
        check(cfg, parse_overrides(job_overrides))
        OmegaConf.set_readonly(cfg.hydra, None)  # as Hydra hands it to a launcher
        with read_write(cfg.hydra), open_dict(cfg.hydra):
            cfg.hydra.job.num = count  # as the launchers number the jobs, while it is judged
            try:
                subdir = check_subdir(cfg, sweep_dir)
            finally:
                cfg.hydra.job.num = MISSING  # the launcher numbers it
        dirs.append(os.path.abspath(os.path.join(sweep_dir, subdir)))
        count += 1

    master, jobs = compose_sweep(inv.config_dir, overrides, on_master, on_count, on_job)
    labels = job_labels([job for job, _ in jobs])
    plan = []
    for num, ((job, cfg), label, run_dir) in enumerate(zip(jobs, labels, dirs, strict=True)):
        with read_write(cfg.hydra), open_dict(cfg.hydra):  # the job says which it is on its
            cfg.hydra.job.env_set[LABEL_KEY] = label  # lines (robodiag.app)
        plan.append(SweepJob(num, job, label, run_dir))
    return JudgedSweep(master=master, jobs=dict(jobs), plan=plan,
                       sweep_dir=os.path.abspath(sweep_dir))


def judge(inv: Invocation) -> Any:
    """Compose the config the run would get and refuse it unless it is safe (module doc);
    then judge its settings, so bad values fail before Hydra makes a run dir.

    Returns what runs, judged: the config of a single run, which
    :func:`robodiag.app.run_judged` runs as it is, or a :class:`JudgedSweep` (``-m``), whose
    jobs :func:`robodiag.app.run_judged_sweep` runs as they are; None for a command that runs
    no job (``--help``, ``--cfg``, ``--info``, ...).
    """
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    if inv.config_dir is not None:
        check_config_dir(inv.config_dir)
    parsed = parse_overrides(inv.overrides)
    check_override_names(parsed)
    launcher = launcher_choice(parsed)
    sweep = inv.multirun and inv.runs_jobs
    reference = _reference(launcher, inv.multirun, mode="MULTIRUN" if sweep else None)
    check = _judged_check(inv, launcher, reference)
    try:
        if sweep:
            judged_sweep = _judge_sweep(inv, check)
            launcher_ray.check_head_answers(judged_sweep.master.hydra.launcher)
            return judged_sweep
        for overrides in sweep_variants(parsed):
            variant = parse_overrides(overrides)
            judged = compose(inv.config_dir, overrides, inv.multirun,
                             then=partial(_check_variant, check, variant))
    except (HydraException, OmegaConfBaseException) as exc:
        raise ConfigError(hydra_error_line(exc)) from None
    except (ValueError, UnicodeDecodeError, OSError) as exc:
        raise ConfigError(f"config cannot be composed: {sanitise(str(exc))}") from None
    # a sweep value without -m is Hydra's to refuse, even one whose values are all the same;
    # without one there is a single variant, the one just judged
    one_run = (not inv.multirun and inv.runs_jobs
               and not any(ov.is_sweep_override() for ov in parsed))
    if one_run:
        check_dir(resolved(judged, "hydra.run.dir"), "hydra.run.dir")
        return judged
    return None


def _check_variant(check: Callable[..., None], variant: Sequence[Any], node: Any) -> None:
    check(node, variant)


def compose_with(inv: Invocation, fn: Callable[[Any, Any], None]) -> None:
    """Compose `inv`'s config (judged before) and call ``fn(cfg, config_loader)`` while Hydra
    is set up (``--help`` lists the groups and options it sees)."""
    from robodiag.hydra_runtime import compose_with as compose_then

    compose_then(inv.config_dir, inv.overrides, inv.multirun, fn)
