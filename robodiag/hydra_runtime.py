"""Hydra set up and run the way ``@hydra.main`` does it: the one module that uses Hydra's
internals (``hydra._internal``).

The gate (robodiag.guard) composes and judges through :func:`hydra_session` and
:func:`compose`; the application (robodiag.app) runs the judged configs through
:func:`run_job` and :func:`run_sweep`, which do what ``Hydra.run`` and ``Hydra.multirun`` do
(logging set-up, callbacks, run dir, sweeper and launcher) without composing again.
"""

from __future__ import annotations

import contextlib
import functools
import os
import threading
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

if TYPE_CHECKING:
    from hydra._internal.config_loader_impl import ConfigLoaderImpl
    from hydra._internal.config_repository import ConfigRepository

#: The file of the ``@hydra.main`` task (robodiag.app): Hydra derives the search path and the
#: job name (``app``) from it, so a composition here and a run there agree.
TASK_FILE = str(Path(__file__).with_name("app.py"))


#: The Hydra version whose defaults robodiag's configs are written for (``@hydra.main``'s
#: ``version_base``).
VERSION_BASE = "1.3"

#: The primary config, and the one that holds only its Hydra part (its ``hydra`` node and
#: the defaults entries of Hydra's own groups): the project's own Hydra node is composed from
#: it, without the plugins' groups.
PRIMARY_CONFIG = "config"
HYDRA_ONLY_CONFIG = "robodiag_hydra_only"

_registered = False
_registering = threading.RLock()
#: Called once robodiag's configs are registered (:func:`after_registering`).
_after_registered: list[Callable[[], None]] = []


def register_configs() -> None:
    """Register robodiag's configs with Hydra, once per process (thread-safe): Hydra's version
    base, and robodiag's schemas, plugin groups and pipelines (robodiag.schema.register_configs)
    and :data:`HYDRA_ONLY_CONFIG` in Hydra's ConfigStore.

    What a library user of robodiag needs before composing; nothing else of Hydra, OmegaConf
    or the interpreter changes (the CLI's own tuning is robodiag.command_tuning).
    """
    global _registered
    with _registering:
        if _registered:
            return
        from hydra import version

        from robodiag import schema

        version.setbase(VERSION_BASE)
        schema.register_configs()
        _store_hydra_only()
        _registered = True
        for then in _after_registered:
            then()
        _after_registered.clear()


def after_registering(then: Callable[[], None]) -> None:
    """Call `then()` once :func:`register_configs` has registered (now, if it has)."""
    with _registering:
        if _registered:
            then()
        else:
            _after_registered.append(then)


def _store_hydra_only() -> None:
    """Store :data:`HYDRA_ONLY_CONFIG`: the primary config's ``hydra`` node and its defaults
    entries of Hydra's groups (``override hydra/...``), nothing else."""
    from hydra.core.config_store import ConfigStore
    from omegaconf import OmegaConf

    from robodiag.paths import conf_dir

    primary = OmegaConf.to_container(OmegaConf.load(conf_dir() / f"{PRIMARY_CONFIG}.yaml"),
                                     resolve=False)
    assert isinstance(primary, dict)
    defaults = [entry for entry in primary.get("defaults") or []
                if entry == "_self_" or (isinstance(entry, dict) and all(
                    str(key).split()[-1].startswith("hydra/") for key in entry))]
    ConfigStore.instance().store(name=HYDRA_ONLY_CONFIG,
                                 node={"defaults": defaults, "hydra": primary.get("hydra") or {}})


@contextlib.contextmanager
def hydra_session(config_dir: str | None) -> Iterator[Any]:
    """A Hydra set up like ``@hydra.main`` sets it up (the same search path and config dir),
    global while the block runs, cleared after it."""
    from hydra._internal.hydra import Hydra
    from hydra._internal.utils import create_automatic_config_search_path, detect_task_name
    from hydra.core.config_search_path import SearchPathQuery
    from hydra.core.global_hydra import GlobalHydra

    from robodiag.paths import conf_dir

    register_configs()
    search_path = create_automatic_config_search_path(TASK_FILE, None, str(conf_dir()))
    if config_dir is not None:
        search_path.prepend(provider="command-line",
                            path=f"file://{os.path.abspath(config_dir)}",
                            anchor=SearchPathQuery(provider="schema"))
    GlobalHydra.instance().clear()
    try:
        yield Hydra.create_main_hydra2(task_name=detect_task_name(TASK_FILE, None),
                                       config_search_path=search_path)
    finally:
        GlobalHydra.instance().clear()


#: The Hydra release whose internals :func:`share_config_store`,
#: :func:`lazy_interpolation_map` and robodiag.config_yaml's job files were verified on;
#: under another one they change nothing.
TUNED_HYDRA = "1.3."


def share_config_store() -> None:
    """From now on in this process, a copy of Hydra's ConfigStore is the store itself.

    Every composition copies the config repository it reads from (``CachingConfigRepository``),
    and with it the structured-config source's ConfigStore: every schema and option stored,
    one process-wide singleton, which the composition only reads (each config it loads is
    a copy, ``ConfigStore.load``). Sharing it composes the same configs without that copy.
    It also makes Hydra's ``Singleton.get_state()`` hold the store itself, not a snapshot.
    Set once, for every thread and every later composition alike (nothing to restore); under
    a Hydra release other than :data:`TUNED_HYDRA` nothing changes.
    """
    import hydra
    from hydra.core.config_store import ConfigStore

    if not hydra.__version__.startswith(TUNED_HYDRA):
        return
    ConfigStore.__deepcopy__ = _same_store  # type: ignore[attr-defined]


def _same_store(store: Any, memo: dict[int, Any]) -> Any:
    return store


def lazy_interpolation_map() -> None:
    """From now on in this process, Hydra builds a config's map of the known choices only when
    one of its defaults is an interpolation (``- db: ${...}``), the only reader of the map.

    Hydra 1.3 builds it for every config of the defaults tree, each time a config node of
    every choice known so far: quadratic in the number of config groups, about a quarter of
    a composition here. The defaults lists are the same; under a Hydra release other than
    :data:`TUNED_HYDRA` nothing changes. Set once, for every thread and composition alike
    (nothing to restore).
    """
    import hydra
    from hydra._internal import defaults_list

    if not hydra.__version__.startswith(TUNED_HYDRA):
        return
    build = defaults_list._create_interpolation_map
    if hasattr(build, "__wrapped__"):  # set before
        return

    @functools.wraps(build)
    def interpolation_map(overrides: Any, defaults: list[Any], self_added: bool) -> Any:
        if any(default.is_interpolation() for default in defaults):
            return build(overrides, defaults, self_added)
        return None  # no default is an interpolation: nothing reads the map

    defaults_list._create_interpolation_map = interpolation_map  # type: ignore[assignment]


def config_repository() -> ConfigRepository:
    """The config repository of the Hydra set up now (one object, where the config loader's
    ``get_group_options`` builds a new one on every call)."""
    from hydra.core.global_hydra import GlobalHydra

    return cast("ConfigLoaderImpl", GlobalHydra.instance().config_loader()).repository


@contextlib.contextmanager
def strict_booleans() -> Iterator[None]:
    """While the block runs, a boolean setting takes only true or false: OmegaConf would read
    any integer (``quiet=2``) or 'yes'/'off' as a boolean. The gate composes inside it."""
    from omegaconf.errors import ValidationError
    from omegaconf.nodes import BooleanNode

    def convert(self: BooleanNode, value: Any) -> bool:  # the method put in place below
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "false"):
            return value.lower() == "true"
        raise ValidationError("Value '$VALUE' is not a valid bool (type $VALUE_TYPE): a boolean "
                              "setting takes true or false")

    saved = BooleanNode.__dict__["_validate_and_convert_impl"]
    BooleanNode._validate_and_convert_impl = convert  # type: ignore[method-assign]
    try:
        yield
    finally:
        BooleanNode._validate_and_convert_impl = saved  # type: ignore[method-assign]


def compose(config_dir: str | None, overrides: list[str], multirun: bool = False,
            then: Callable[[Any], None] | None = None) -> Any:
    """Compose like ``@hydra.main`` does: the same search path, config dir and overrides.

    `then(cfg)`, if given, runs while Hydra's global state is set (as inside a task).
    """
    from hydra.types import RunMode

    with strict_booleans(), hydra_session(config_dir) as hydra:
        mode = RunMode.MULTIRUN if multirun else RunMode.RUN
        cfg = hydra.compose_config(PRIMARY_CONFIG, overrides, run_mode=mode,
                                   with_log_configuration=False)
        if then is not None:
            then(cfg)
        return cfg


def compose_hydra(overrides: list[str], multirun: bool) -> Any:
    """The project's own ``hydra`` node with `overrides` (of Hydra's own settings), composed
    from the primary config's Hydra part only, without any user input (no config dir)."""
    from hydra.types import RunMode
    from omegaconf import OmegaConf, open_dict

    with strict_booleans(), hydra_session(None) as hydra:
        mode = RunMode.MULTIRUN if multirun else RunMode.RUN
        cfg = hydra.compose_config(HYDRA_ONLY_CONFIG, overrides, run_mode=mode,
                                   with_log_configuration=False)
        with open_dict(cfg):  # as composed from the primary config, whose part it is
            OmegaConf.set_readonly(cfg.hydra, False)
            cfg.hydra.job.config_name = PRIMARY_CONFIG
        return cfg.hydra


def compose_with(config_dir: str | None, overrides: list[str], multirun: bool,
                 fn: Callable[[Any, Any], None]) -> None:
    """Compose a config and call ``fn(cfg, config_loader)`` while Hydra is set up."""
    from hydra.core.global_hydra import GlobalHydra

    compose(config_dir, overrides, multirun,
            then=lambda cfg: fn(cfg, GlobalHydra.instance().config_loader()))


def compose_sweep(config_dir: str | None, overrides: list[str],
                  on_master: Callable[[Any], None], on_count: Callable[[int], None],
                  on_job: Callable[[Any, list[str]], None],
                  ) -> tuple[Any, list[tuple[tuple[str, ...], Any]]]:
    """Compose a sweep as Hydra's multirun does, then every job as its basic sweeper and the
    launchers would (the same overrides, in the same order).

    ``on_master(cfg)`` judges the multirun config, ``on_count(n)`` the number of jobs before
    any is composed, ``on_job(cfg, overrides)`` each job's config with Hydra's record of the
    hydra overrides and the job's own. Returns the multirun config and each job's overrides
    and config, in order.
    """
    from hydra.types import RunMode

    with strict_booleans(), hydra_session(config_dir) as hydra:
        master = hydra.compose_config(PRIMARY_CONFIG, overrides, run_mode=RunMode.MULTIRUN,
                                      with_log_configuration=False)
        on_master(master)
        recorded = overrides_of(master.hydra.overrides.hydra)
        jobs = sweep_jobs(hydra.config_loader, master)
        on_count(len(jobs))
        configs = []
        with shared_defaults(hydra.config_loader):
            for job in jobs:
                cfg = hydra.config_loader.load_sweep_config(master, job)
                on_job(cfg, [*recorded, *job])
                configs.append((tuple(job), cfg))
        return master, configs


def overrides_of(record: Any) -> list[str]:
    """A list of overrides Hydra recorded (``hydra.overrides.hydra`` or ``.task``)."""
    from omegaconf import OmegaConf

    return [str(o) for o in OmegaConf.to_container(record, resolve=False) or []]


def sweep_jobs(config_loader: Any, master: Any) -> list[list[str]]:
    """Each job's overrides of the multirun config `master`, in order, as Hydra's basic
    sweeper lists them."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser

    params = [f"{k}={v}" for k, v in (master.hydra.sweeper.get("params") or {}).items()]
    task = overrides_of(master.hydra.overrides.task)
    parser = OverridesParser.create(config_loader=config_loader)
    batches = BasicSweeper.split_arguments(parser.parse_overrides([*params, *task]),
                                           master.hydra.sweeper.get("max_batch_size"))
    return [list(job) for batch in batches for job in batch]


#: The Hydra release whose composition :func:`shared_defaults` follows step by step; under
#: another one every job is composed in full.
SHARED_DEFAULTS_HYDRA = "1.3."


@contextlib.contextmanager
def shared_defaults(config_loader: Any) -> Iterator[None]:
    """While the block runs, `config_loader` composes the jobs of a sweep that choose the same
    config-group options from one defaults list, built and merged once.

    Hydra's ``load_configuration`` builds a job's config in two parts: the defaults list and
    its configs merged (what the config-group overrides choose: the costly part), then the
    job's other overrides applied to that and recorded in its ``hydra`` node. The first part
    depends only on the config name, the config sources, the mode and the group overrides, so
    it is kept per such key and each job gets its own deep copy; the second part is Hydra's
    own code, run for every job. Each composition still gets a caching config repository of
    its own (merging takes the loaded configs' nodes without copying them); the repository it
    caches for is copied once per search path, not for every job.
    """
    import hydra
    from hydra._internal import config_loader_impl
    from hydra._internal.config_repository import CachingConfigRepository
    from hydra.core.override_parser.overrides_parser import OverridesParser

    if not hydra.__version__.startswith(SHARED_DEFAULTS_HYDRA):
        yield
        return
    import copy
    import dataclasses

    build_defaults = config_loader_impl.create_defaults_list
    merge_defaults = config_loader._compose_config_from_defaults_list
    lists: dict[tuple[Any, ...], Any] = {}
    merged: dict[int, Any] = {}
    delegates: dict[tuple[Any, ...], Any] = {}

    def parse_with_repo(config_name: str | None, overrides: list[str]) -> tuple[list[Any], Any]:
        # ConfigLoaderImpl._parse_overrides_and_create_caching_repo, with the deep copy of the
        # repository (CachingConfigRepository.__init__) made once per search-path override
        parsed = OverridesParser.create().parse_overrides(overrides=overrides)
        key = (config_name, *(o.input_line for o in parsed
                              if o.get_key_element() == "hydra.searchpath"))
        if key not in delegates:
            delegates[key] = copy.deepcopy(config_loader.repository)
        repo = CachingConfigRepository.__new__(CachingConfigRepository)
        repo.delegate, repo.cache = delegates[key], {}
        config_loader._process_config_searchpath(config_name, parsed, repo)
        return parsed, repo

    def defaults_list(repo: Any, config_name: str | None, overrides_list: list[Any],
                      prepend_hydra: bool, skip_missing: bool) -> Any:
        chosen, values = [], []
        for override in overrides_list:  # as hydra's defaults_list.Overrides sorts them
            if override.is_sweep_override():
                continue
            is_group = repo.group_exists(override.key_or_group)
            if isinstance(override.value(), dict) or not is_group:
                values.append(override)
            else:
                chosen.append(override.input_line)
        sources = tuple((source.provider, source.path) for source in repo.get_sources())
        key = (config_name, prepend_hydra, skip_missing, sources, tuple(chosen))
        if key not in lists:
            lists[key] = build_defaults(repo=repo, config_name=config_name,
                                        overrides_list=overrides_list,
                                        prepend_hydra=prepend_hydra, skip_missing=skip_missing)
        return dataclasses.replace(lists[key], config_overrides=values)

    def compose_defaults(defaults: list[Any], repo: Any) -> Any:
        if id(defaults) not in merged:
            merged[id(defaults)] = (defaults, merge_defaults(defaults=defaults, repo=repo))
        return copy.deepcopy(merged[id(defaults)][1])

    config_loader_impl.create_defaults_list = defaults_list
    config_loader._compose_config_from_defaults_list = compose_defaults
    config_loader._parse_overrides_and_create_caching_repo = parse_with_repo
    try:
        yield
    finally:
        config_loader_impl.create_defaults_list = build_defaults
        del config_loader._compose_config_from_defaults_list
        del config_loader._parse_overrides_and_create_caching_repo


def run_job(config_dir: str | None, overrides: list[str], cfg: Any,
            task: Callable[[Any], Any]) -> None:
    """Run `task` on `cfg`, a config composed and judged before, as ``Hydra.run`` runs a job:
    its logging set-up, callbacks, run dir and job runtime. Nothing is composed again."""
    import logging

    import hydra._internal.hydra as hydra_module
    from hydra._internal.callbacks import Callbacks
    from hydra.core.utils import configure_log
    from hydra.core.utils import run_job as hydra_run_job
    from hydra.types import HydraContext, RunMode
    from omegaconf import open_dict, read_write

    with read_write(cfg.hydra), open_dict(cfg.hydra):  # as Hydra records a run it composed
        cfg.hydra.mode = RunMode.RUN
        cfg.hydra.overrides.hydra.append("hydra.mode=RUN")
    with hydra_session(config_dir) as hydra:
        configure_log(cfg.hydra.hydra_logging, cfg.hydra.verbose)
        # what Hydra.run's compose_config logs with hydra.verbose (it composes for the listing
        # only; the run keeps `cfg`)
        hydra_module.log = logging.getLogger(hydra_module.__name__)
        hydra._print_debug_info(PRIMARY_CONFIG, [*overrides, "hydra.mode=RUN"], RunMode.RUN)
        callbacks = Callbacks(cfg)
        callbacks.on_run_start(config=cfg, config_name=PRIMARY_CONFIG)
        done = hydra_run_job(hydra_context=HydraContext(config_loader=hydra.config_loader,
                                                        callbacks=callbacks),
                             task_function=task, config=cfg, job_dir_key="hydra.run.dir",
                             job_subdir_key=None, configure_logging=True)
        callbacks.on_run_end(config=cfg, config_name=PRIMARY_CONFIG, job_return=done)
        _ = done.return_value  # raises the task's exception, as Hydra.run does


@contextlib.contextmanager
def without_hydra(cfg: Any) -> Iterator[Any]:
    """`cfg` without its ``hydra`` node while the block runs (what a task sees of it), with
    every other node as it is, keys in order: no copy of the config, the node put back after."""
    content = cfg.__dict__["_content"]
    saved = dict(content)
    content.pop("hydra", None)
    try:
        yield cfg
    finally:
        content.clear()
        content.update(saved)


def run_sweep(config_dir: str | None, overrides: list[str], master: Any,
              task: Callable[[Any], Any], loader: Callable[[Any], Any]) -> None:
    """Run a sweep as ``Hydra.multirun`` runs one (logging set-up, callbacks, sweeper and
    launcher) on `master`, a multirun config composed and judged before. The sweeper and the
    launcher ask ``loader(hydra's config loader)`` for each job's config."""
    import logging

    import hydra._internal.hydra as hydra_module
    from hydra._internal.callbacks import Callbacks
    from hydra.core.plugins import Plugins
    from hydra.core.utils import configure_log
    from hydra.types import HydraContext, RunMode

    with hydra_session(config_dir) as hydra:
        configure_log(master.hydra.hydra_logging, master.hydra.verbose)
        hydra_module.log = logging.getLogger(hydra_module.__name__)
        hydra._print_debug_info(PRIMARY_CONFIG, [*overrides, "hydra.mode=MULTIRUN"],
                                RunMode.MULTIRUN)
        callbacks = Callbacks(master)
        callbacks.on_multirun_start(config=master, config_name=PRIMARY_CONFIG)
        sweeper = Plugins.instance().instantiate_sweeper(
            config=master, task_function=task,
            hydra_context=HydraContext(config_loader=loader(hydra.config_loader),
                                       callbacks=callbacks))
        sweeper.sweep(arguments=overrides_of(master.hydra.overrides.task))
        callbacks.on_multirun_end(config=master, config_name=PRIMARY_CONFIG)
