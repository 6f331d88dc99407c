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

Then the judged configs run as they are, never composed again: a single run through
:func:`robodiag.app.run_judged`, a sweep through :func:`robodiag.app.run_judged_sweep`, whose
sweeper and launcher get each job's judged config from :class:`JudgedConfigLoader`. Only
commands that run no job (``--cfg``, ``--info``, ``--help``) go through ``@hydra.main``.
Error lines quote at most a short token of a value (:func:`quote`, :func:`sanitise`).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import re
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from robodiag import launcher_ray
from robodiag.errors import ConfigError

PLAIN_NAME = re.compile(r"^[A-Za-z0-9_-]+$")
PLAIN_PACKAGE = re.compile(r"^[A-Za-z0-9_]+(\.[A-Za-z0-9_]+)*$")

#: Keys through which Hydra or OmegaConf could import and call arbitrary code.
CALLABLE_KEYS = ("_target_", "_partial_", "_args_", "_recursive_", "_convert_", "()")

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

#: Flags refused outright, with the reason.
REFUSED_FLAGS = {
    "-cp/--config-path": "robodiag's primary config is fixed; add your own config files with "
                     "--config-dir DIR",
    "-cn/--config-name": "robodiag's primary config is fixed; choose a robot with +robot=<name> "
                     "(add your own with --config-dir DIR)",
    "--experimental-rerun": "it unpickles a file, which can run any code; rerun with the "
                            "overrides from the run's .hydra/overrides.yaml",
    "-sc/--shell-completion": "shell completion is not supported",
}

#: Limits of the strict YAML read of --config-dir files.
MAX_YAML_BYTES = 1 << 20
MAX_YAML_NODES = 200_000
MAX_CONFIG_FILES = 10_000
MAX_SWEEP_COMPOSES = 64


@dataclass
class Invocation:
    """A parsed command line: Hydra's flags (canonical) and the overrides."""

    overrides: list[str] = field(default_factory=list)
    config_dir: str | None = None
    multirun: bool = False
    flags: list[str] = field(default_factory=list)
    help: bool = False

    @property
    def runs_jobs(self) -> bool:
        """True when the command runs the task (not help, a listing or a printed config)."""
        shows = ("--hydra-help", "--version", "--cfg", "--info")
        return not self.help and not any(f in self.flags for f in shows)

    def argv(self) -> list[str]:
        """The canonical command line handed to Hydra. ``--hydra-help`` describes Hydra itself
        and composes with logging set up: it gets neither the config dir nor the overrides."""
        if "--hydra-help" in self.flags:
            return ["--hydra-help"]
        head = list(self.flags)
        if self.config_dir is not None:
            head += ["--config-dir", self.config_dir]
        if self.multirun:
            head.append("--multirun")
        return [*head, *self.overrides]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # argparse would print usage and exit 2
        raise ConfigError(f"bad command line: {message}; see python -m robodiag --help")


def _parser() -> _Parser:
    parser = _Parser(prog="robodiag", add_help=False, allow_abbrev=False)
    parser.add_argument("--help", "-h", action="store_true")
    parser.add_argument("--hydra-help", action="store_true")
    parser.add_argument("--version", action="store_true")
    parser.add_argument("--cfg", "-c", choices=["job", "hydra", "all"])
    parser.add_argument("--resolve", action="store_true")
    parser.add_argument("--package", "-p")
    parser.add_argument("--run", "-r", action="store_true")
    parser.add_argument("--multirun", "-m", action="store_true")
    parser.add_argument("--config-dir", "-cd")
    parser.add_argument("--info", "-i", nargs="?", const="all",
                        choices=["all", "config", "defaults", "defaults-tree", "plugins",
                                 "searchpath"])
    for flag, short in (("--config-path", "-cp"), ("--config-name", "-cn"),
                        ("--experimental-rerun", None)):
        parser.add_argument(flag, *([short] if short else []), dest=flag.strip("-"))
    parser.add_argument("--shell-completion", "-sc", dest="shell-completion",
                        action="store_true")
    parser.add_argument("overrides", nargs="*")
    return parser


def parse_argv(argv: Sequence[str]) -> Invocation:
    """Parse robodiag's command line exactly (no abbreviated flags); refuse risky flags."""
    args = _parser().parse_intermixed_args(list(argv))
    for flag, why in REFUSED_FLAGS.items():
        if getattr(args, flag.split("/")[-1].strip("-")):
            raise ConfigError(f"{flag} is refused: {why}")
    commands = [name for name, on in (("--run", args.run), ("--multirun", args.multirun),
                                      ("--cfg", args.cfg), ("--info", args.info)) if on]
    if len(commands) > 1:
        raise ConfigError(f"{' and '.join(commands)} cannot be combined: give one of --run, "
                          "--multirun, --cfg, --info")
    inv = Invocation(overrides=list(args.overrides), config_dir=args.config_dir,
                     multirun=args.multirun, help=args.help)
    if args.config_dir is not None and not args.config_dir:
        raise ConfigError("--config-dir needs a directory, e.g. --config-dir my_conf")
    if args.package is not None and not (args.package in ("_global_", "")
                                         or PLAIN_PACKAGE.match(args.package)):
        raise ConfigError(f"--package {args.package!r}: use a plain dotted name, e.g. hydra.run")
    for name, value in (("--hydra-help", args.hydra_help), ("--version", args.version),
                        ("--resolve", args.resolve), ("--run", args.run)):
        if value:
            inv.flags.append(name)
    if args.cfg:
        inv.flags += ["--cfg", args.cfg]
    if args.package is not None:
        inv.flags += ["--package", args.package]
    if args.info:
        inv.flags += ["--info", args.info]
    return inv


#: A config key path (``robot.twin.robot_spread.mass``, ``list[2]``): shown whole up to
#: `_KEY_LIMIT` characters, since it names where the fix goes and carries no file text.
_KEY_PATH = re.compile(r"[A-Za-z_][A-Za-z0-9_\-]*(?:\.[A-Za-z0-9_\-]+|\[\d+\])*")
_KEY_LIMIT = 80


def quote(value: Any, limit: int = 24) -> str:
    """`value` as a short, printable, quoted token for an error line (never a file's text)."""
    text = "".join(c if c.isprintable() else "?" for c in str(value))
    if len(text) <= _KEY_LIMIT and _KEY_PATH.fullmatch(text):
        return repr(text)
    return repr(text if len(text) <= limit else text[:limit] + "...")


# --------------------------------------------------------------------------- YAML files
def _inside(path: str, root: str) -> bool:
    real = os.path.realpath(path)
    return real == root or real.startswith(root + os.sep)


def _yaml_files(root: Path) -> Iterator[Path]:
    """Every YAML file under `root`, following symlinked folders (as Hydra does), once each.

    A file or folder that resolves outside `root` (a symlink out of it) is refused, named by
    its path: a config dir's files are read only inside it.
    """
    seen: set[str] = set()
    count = 0
    top = os.path.realpath(root)
    for folder, dirs, files in os.walk(root, followlinks=True):
        real = os.path.realpath(folder)
        if not _inside(folder, top):
            raise ConfigError(f"--config-dir {root}: folder {folder} is a symlink that resolves "
                              "outside the config dir; a config dir's files are read only "
                              "inside it (copy the files in)")
        if real in seen:
            dirs[:] = []
            continue
        seen.add(real)
        for name in sorted(files):
            if name.endswith((".yaml", ".yml")):
                count += 1
                if count > MAX_CONFIG_FILES:
                    raise ConfigError(f"--config-dir {root}: more than {MAX_CONFIG_FILES} YAML "
                                      "files; point it at your config folder")
                path = Path(folder) / name
                if not _inside(str(path), top):
                    raise ConfigError(f"--config-dir file {path} is a symlink that resolves "
                                      "outside the config dir; a config dir's files are read "
                                      "only inside it (copy the file in)")
                yield path


def yaml_problem(exc: Exception) -> str:
    """What a YAML parser found wrong and where (line, column), without the file's text."""
    problem = " ".join(str(getattr(exc, "problem", None) or "cannot be parsed").split())
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return sanitise(problem, 80) + where


#: A quoted value in a library's message: opened after a space or bracket, closed before one.
_QUOTED = re.compile(r"""(?:(?<=^)|(?<=[\s(\[{=:,]))(['"])((?:(?!\1).)*)\1(?=$|[\s)\]}.,:;])""")
#: OmegaConf's trailer: the key, then the node's types.
_TRAILER = re.compile(r"\s*full_key: ([^\s)]*)(\s+reference_type=[^\s)]+)?"
                      r"(\s+object_type=[^\s)]+)?")


def sanitise(text: str, limit: int = 300) -> str:
    """A library's message for an error line: one line, printable, each quoted value cut to a
    short token (a config value can be a file's text), at most `limit` characters."""
    line = " ".join("".join(c if c.isprintable() else " " for c in str(text)).split())
    line = _TRAILER.sub(lambda m: f" (key {quote(m.group(1), 60)})" if m.group(1) else "", line)
    line = _QUOTED.sub(lambda m: quote(m.group(2)), line)
    return line if len(line) <= limit else line[:limit] + "..."


def _strict_loader() -> type:
    import yaml

    class StrictLoader(yaml.SafeLoader):
        """Safe YAML that refuses duplicate keys."""

        def construct_mapping(self, node: Any, deep: bool = False) -> Any:
            keys = set()
            for key_node, _ in node.value:
                key = self.construct_object(key_node, deep=True)
                if key in keys:
                    raise ConfigError(f"duplicate key {quote(key)} at line "
                                      f"{key_node.start_mark.line + 1}")
                keys.add(key)
            return super().construct_mapping(node, deep)

    return StrictLoader


def _expanded_size(node: Any, where: str) -> int:
    """Node count of a YAML graph with aliases expanded; refuse cycles and bombs."""
    import yaml

    sizes: dict[int, int] = {}
    active: set[int] = set()

    def size(n: Any) -> int:
        key = id(n)
        if key in sizes:
            return sizes[key]
        if key in active:
            raise ConfigError(f"{where}: a YAML alias refers to itself (line "
                              f"{n.start_mark.line + 1}); write the value out")
        active.add(key)
        total = 1
        if isinstance(n, yaml.SequenceNode):
            total += sum(size(c) for c in n.value)
        elif isinstance(n, yaml.MappingNode):
            total += sum(size(k) + size(v) for k, v in n.value)
        active.discard(key)
        sizes[key] = total
        if total > MAX_YAML_NODES:
            raise ConfigError(f"{where}: expands to more than {MAX_YAML_NODES} values through "
                              "YAML aliases; write the config out without alias fan-out")
        return total

    return size(node)


def _defaults_entries(data: Any) -> list[Any]:
    defaults = data.get("defaults") if isinstance(data, dict) else None
    if defaults is None:
        return []
    return defaults if isinstance(defaults, list) else [defaults]


def _check_group_path(text: str, where: str) -> None:
    """A defaults entry's ``group/option@package`` must be made of plain names."""
    words = text.split()
    if words and words[0] in ("override", "optional"):
        words = words[1:]
    if len(words) == 2 and words[0] in ("override", "optional"):
        words = words[1:]
    if len(words) != 1:
        raise ConfigError(f"{where}: defaults entry {text!r} is not 'group@package'")
    path, _, package = words[0].partition("@")
    parts = path.lstrip("/").split("/")
    if not all(PLAIN_NAME.match(p) for p in parts) or (package and not (
            package in ("_here_", "_global_", "_group_") or PLAIN_PACKAGE.match(package))):
        raise ConfigError(f"{where}: defaults entry {text!r} is refused: groups, options and "
                          "packages are plain names ([A-Za-z0-9_-], no '..' or '/' paths)")


def check_config_dir(directory: str) -> None:
    """Read every YAML file of a user config dir strictly; defaults entries use plain names."""
    import yaml

    root = Path(directory)
    if not root.is_dir():
        raise ConfigError(f"--config-dir {directory}: no such directory")
    loader = _strict_loader()
    for path in _yaml_files(root):
        where = f"--config-dir file {path}"
        try:
            if not path.is_file():
                raise ConfigError(f"{where}: not a regular file")
            if path.stat().st_size > MAX_YAML_BYTES:
                raise ConfigError(f"{where}: larger than {MAX_YAML_BYTES} bytes; a config "
                                  "file is small")
            raw = path.read_bytes()
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ConfigError(f"{where}: not UTF-8 text (byte {exc.start}); save it as "
                              "UTF-8") from None
        except OSError as exc:
            raise ConfigError(f"{where}: cannot be read ({exc.strerror})") from None
        for line in text.splitlines():
            stripped = line.strip()
            if not stripped:
                continue
            if not re.match(r"^\s*#\s*@", stripped):
                break
            words = stripped.lstrip("#").split()
            if len(words) != 2:
                raise ConfigError(f"{where}: header {stripped!r} must be '# @package <name>'")
        try:
            node = yaml.compose(text, Loader=loader)
            if node is not None:
                _expanded_size(node, where)
            data = yaml.load(text, Loader=loader)  # noqa: S506 - a SafeLoader subclass
        except ConfigError as exc:
            text_ = str(exc)
            raise ConfigError(text_ if text_.startswith(where) else f"{where}: {text_}") from None
        except yaml.YAMLError as exc:
            raise ConfigError(f"{where} is not valid YAML ({yaml_problem(exc)})") from None
        for entry in _defaults_entries(data):
            if isinstance(entry, str):
                if entry != "_self_":
                    _check_group_path(entry, where)
            elif isinstance(entry, dict) and len(entry) == 1:
                (key, value), = entry.items()
                _check_group_path(str(key), where)
                values = value if isinstance(value, list) else [value]
                for v in values:
                    if v is not None and not PLAIN_NAME.match(str(v)):
                        raise ConfigError(f"{where}: defaults entry {entry!r} is refused: "
                                          "options are plain names ([A-Za-z0-9_-])")
            else:
                raise ConfigError(f"{where}: defaults entry {entry!r} is not "
                                  "'group: option' or a config name")


# --------------------------------------------------------------------------- overrides
def _parse_overrides(overrides: Sequence[str]) -> list[Any]:
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.errors import HydraException

    try:
        return OverridesParser.create().parse_overrides(list(overrides))
    except HydraException as exc:
        raise ConfigError(" ".join(str(exc).split())) from None


def _check_override_names(parsed: Sequence[Any]) -> None:
    """Group options and packages on the command line are plain names.

    A dotted key (``a.b=...``) sets a value, judged in the composed config; any other key is a
    config group (or a top-level setting), whose every option must be a plain name.
    """
    for ov in parsed:
        key = ov.key_or_group
        if ov.package is not None and ov.package not in ("_global_", "") and (
                not PLAIN_PACKAGE.match(ov.package)):
            raise ConfigError(f"override '{ov.input_line}' is refused: a package is a plain "
                              "dotted name")
        if "." in key:
            continue
        if not all(PLAIN_NAME.match(part) for part in key.split("/")):
            raise ConfigError(f"override '{ov.input_line}' is refused: config groups are "
                              "plain names ([A-Za-z0-9_-])")
        for value in _values(ov):
            if isinstance(value, str) and not PLAIN_NAME.match(value):
                raise ConfigError(
                    f"override '{ov.input_line}' is refused: option '{value}' is not a plain "
                    "name ([A-Za-z0-9_-]); put your own configs in a --config-dir")


def _values(ov: Any) -> list[Any]:
    """The value(s) of an override: each value of a sweep, or the one value."""
    from hydra.core.override_parser.types import ValueType

    if ov.is_delete() and ov.value() is None:
        return []
    if ov.is_sweep_override():
        if ov.value_type == ValueType.GLOB_CHOICE_SWEEP:
            raise ConfigError(f"override '{ov.input_line}': glob sweeps are not supported; "
                              "list the options (a,b,c)")
        return list(ov.sweep_string_iterator())
    value = ov.value()
    return [value] if not isinstance(value, (list, dict)) else []


def _sweep_variants(parsed: Sequence[Any]) -> list[list[str]]:
    """Override lists without sweeps: each value of every sweep once (first of the others)."""
    plain: list[str] = []
    sweeps: list[tuple[int, list[str]]] = []
    for i, ov in enumerate(parsed):
        if ov.is_sweep_override():
            prefix = ov.input_line.split("=", 1)[0]
            sweeps.append((i, [f"{prefix}={v}" for v in _values(ov)]))
            plain.append("")
        else:
            plain.append(ov.input_line)
    if not sweeps:
        return [plain]
    base = list(plain)
    for i, options in sweeps:
        base[i] = options[0]
    variants = []
    for i, options in sweeps:
        for option in options:
            variant = list(base)
            variant[i] = option
            variants.append(variant)
    if len(variants) > MAX_SWEEP_COMPOSES:
        raise ConfigError(f"a sweep of {len(variants)} values is more than robodiag checks "
                          f"({MAX_SWEEP_COMPOSES}); split it into several commands")
    unique = {tuple(v): v for v in variants}
    return list(unique.values())


def hydra_error_line(exc: BaseException) -> str:
    """A Hydra/OmegaConf error as one line: what, where, and the choices Hydra knows."""
    from hydra.errors import MissingConfigException

    if isinstance(exc, MissingConfigException) and exc.missing_cfg_file:
        group, _, option = exc.missing_cfg_file.rpartition("/")
        options = ", ".join(o for o in (exc.options or []) if not o.endswith("_schema"))
        if group:
            plus = "+" if group == "robot" else ""  # robot is added to the defaults
            hint = f"{plus}{group}=<name>"
            return f"unknown {group} '{option}'; choices: {options or 'none'} ({hint})"
    text = " ".join(str(exc).split())
    cause = exc.__cause__
    key = getattr(cause, "full_key", None)
    if key and "not in" in str(cause):
        from robodiag.validate import allowed_keys_hint

        return sanitise(f"unknown config key '{key}'; {allowed_keys_hint(key)}")
    if cause is not None and str(cause) and str(cause) not in text:
        text += " (" + " ".join(str(cause).split()) + ")"
    return sanitise(text.replace("Error merging override ", "bad override "))


# --------------------------------------------------------------------------- composition
@contextlib.contextmanager
def hydra_session(inv: Invocation) -> Iterator[Any]:
    """A Hydra set up like ``@hydra.main`` sets it up (the same search path and config dir),
    global while the block runs, cleared after it."""
    from hydra._internal.hydra import Hydra
    from hydra._internal.utils import create_automatic_config_search_path, detect_task_name
    from hydra.core.config_search_path import SearchPathQuery
    from hydra.core.global_hydra import GlobalHydra

    from robodiag import app
    from robodiag.paths import conf_dir

    search_path = create_automatic_config_search_path(app.__file__, None, str(conf_dir()))
    if inv.config_dir is not None:
        search_path.prepend(provider="command-line",
                            path=f"file://{os.path.abspath(inv.config_dir)}",
                            anchor=SearchPathQuery(provider="schema"))
    GlobalHydra.instance().clear()
    try:
        # the job name @hydra.main gives the task (``app``), so a run and a sweep's jobs agree
        yield Hydra.create_main_hydra2(task_name=detect_task_name(app.__file__, None),
                                       config_search_path=search_path)
    finally:
        GlobalHydra.instance().clear()


@contextlib.contextmanager
def strict_booleans() -> Iterator[None]:
    """While the block runs, a boolean setting takes only true or false: OmegaConf would read
    any integer (``quiet=2``) or 'yes'/'off' as a boolean. The gate composes inside it."""
    from omegaconf.errors import ValidationError
    from omegaconf.nodes import BooleanNode

    def convert(node: Any, value: Any) -> bool:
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


def _compose(inv: Invocation, overrides: list[str],
             then: Callable[[Any], None] | None = None) -> Any:
    """Compose like ``@hydra.main`` does: the same search path, config dir and overrides.

    `then(cfg)`, if given, runs while Hydra's global state is set (as inside a task).
    """
    from hydra.types import RunMode

    with strict_booleans(), hydra_session(inv) as hydra:
        mode = RunMode.MULTIRUN if inv.multirun else RunMode.RUN
        cfg = hydra.compose_config("config", overrides, run_mode=mode,
                                   with_log_configuration=False)
        if then is not None:
            then(cfg)
        return cfg


def compose_with(inv: Invocation, fn: Callable[[Any, Any], None]) -> None:
    """Compose `inv`'s config and call ``fn(cfg, config_loader)`` while Hydra is set up."""
    from hydra.core.global_hydra import GlobalHydra

    _compose(inv, inv.overrides,
             then=lambda cfg: fn(cfg, GlobalHydra.instance().config_loader()))


def _plain(node: Any) -> Any:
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


def scan_callables(node: Any, path: str = "") -> None:
    """Refuse any `_target_`-like or ``()`` key in a plain config container."""
    if isinstance(node, dict):
        for key, value in node.items():
            where = f"{path}.{key}" if path else str(key)
            if key in CALLABLE_KEYS:
                raise ConfigError(f"config key '{where}' is refused: components are chosen by "
                                  "registered name (e.g. rules=nelson), never by _target_")
            scan_callables(value, where)
    elif isinstance(node, list):
        for i, value in enumerate(node):
            scan_callables(value, f"{path}[{i}]")


def _judge_hydra(mine: dict[str, Any], ours: dict[str, Any], config_dir: str | None,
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


def _judge_choices(hydra_node: dict[str, Any]) -> None:
    """Every recorded choice is a plain name and a real option of an existing group: no
    ``../`` path, no package into Hydra's own config, and none made up with
    ``+hydra.runtime.choices.x=...`` (choices become the runs' ``choice.*`` tags)."""
    from hydra.core.global_hydra import GlobalHydra

    repository = GlobalHydra.instance().config_loader().repository  # no copy per group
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
        if option is not None and str(option) not in repository.get_group_options(path):
            raise ConfigError(f"config choice '{group}={option}' is refused: it is not an option "
                              "of a config group")


def _preflight(cfg: Any) -> None:
    """Judge the settings of the run before Hydra makes a run dir: what the task would judge
    first (schema, registry, every planned stage's own check), so bad values fail at once."""
    from hydra.core.hydra_config import HydraConfig
    from omegaconf import DictConfig, OmegaConf, open_dict

    from robodiag.runner import Runner
    from robodiag.tracking import check_settings
    from robodiag.validate import check_components, check_config

    HydraConfig.instance().set_config(cfg)
    task = OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])
    with open_dict(task):
        check_config(task)
    if isinstance(task.get("tracking"), DictConfig):
        check_settings(task.tracking)
    if task.get("stage"):
        runner = Runner(task, Path("."))
        check_components(task, {key for ps in runner.order for key in ps.definition.config})


def _launcher_choice(parsed: Sequence[Any]) -> str:
    """The launcher the command line asks for (basic unless ``hydra/launcher=...``)."""
    choice = "basic"
    for ov in parsed:
        if ov.key_or_group == "hydra/launcher":
            values = _values(ov)
            if len(values) != 1:
                raise ConfigError("hydra/launcher takes one launcher, not a sweep")
            choice = str(values[0])
    if choice not in LAUNCHERS:
        raise ConfigError(f"hydra/launcher={choice} is refused: choose one of "
                          f"{', '.join(LAUNCHERS)}")
    if choice == "ray":
        launcher_ray.check_installed()
    return choice


def _reference(launcher: str, multirun: bool, mode: str | None = None) -> dict[str, Any]:
    """The project's own ``hydra`` node with `launcher` (and ``hydra.mode``, as Hydra sets it
    for a sweep), composed without any user input."""
    overrides = [f"hydra/launcher={launcher}", *([f"hydra.mode={mode}"] if mode else [])]
    reference = _plain(_compose(Invocation(multirun=multirun), overrides))
    node = reference.get("hydra") or {}
    if (node.get("launcher") or {}).get("_target_") != LAUNCHERS[launcher]:
        raise ConfigError(f"hydra/launcher={launcher} does not name its own launcher class; "
                          "reinstall robodiag")
    return node


@dataclass
class JudgedSweep:
    """A sweep the gate composed and judged: its multirun config and each job's config, keyed
    by the job's overrides (as Hydra's sweeper lists them)."""

    master: Any
    jobs: dict[tuple[str, ...], Any]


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


def _check_dir(value: Any, setting: str) -> str:
    """The resolved text of a run or sweep dir: not empty (Hydra would write into the working
    directory without saying so)."""
    text = "" if value is None else str(value)
    if not text.strip():
        example = f"{setting}=outputs/{'multirun' if 'sweep' in setting else 'runs'}/mine"
        raise ConfigError(f"{setting} is empty: a run needs a directory of its own (e.g. "
                          f"{example}); Hydra would write into the working directory")
    return text


def _resolved(cfg: Any, key: str) -> Any:
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

    try:
        return OmegaConf.select(cfg, key, throw_on_missing=True)
    except OmegaConfBaseException as exc:
        raise ConfigError(f"{key} cannot be resolved ({sanitise(str(exc), 120)}); "
                          "give a plain path") from None


def _check_subdir(cfg: Any, sweep_dir: str) -> None:
    """A job's resolved sweep subdir stays inside the sweep dir: relative, no '..'."""
    subdir = _resolved(cfg, "hydra.sweep.subdir")
    text = "" if subdir is None else str(subdir)
    parts = Path(text).parts
    inside = os.path.normpath(os.path.join(sweep_dir, text))
    if (not text.strip() or os.path.isabs(text) or ".." in parts
            or not inside.startswith(os.path.normpath(sweep_dir) + os.sep)):
        raise ConfigError(f"hydra.sweep.subdir of job {cfg.hydra.job.num} resolves to "
                          f"{quote(text, 80)}, outside hydra.sweep.dir: a job's dir is a relative "
                          "path without '..' (check the values that "
                          "${hydra.job.override_dirname} puts in it)")


def _judged_check(inv: Invocation, launcher: str, reference: dict[str, Any]) -> Callable:
    """``check(node, overrides)``: judge one composed config (module doc, step 3)."""

    def check(node: Any, overrides: Sequence[Any], preflight: bool = True) -> None:
        cfg = _plain(node)
        hydra_node = cfg.pop("hydra", {}) or {}
        _judge_choices(hydra_node)
        scan_callables(cfg)
        chosen = ((hydra_node.get("runtime") or {}).get("choices") or {}).get("hydra/launcher")
        if chosen != launcher:
            raise ConfigError(f"hydra/launcher={chosen} (from a config file) is refused: choose "
                              "the launcher on the command line "
                              f"(hydra/launcher={'|'.join(LAUNCHERS)})")
        _judge_hydra(hydra_node, reference, inv.config_dir, overrides)
        if preflight and inv.runs_jobs:
            _preflight(node)

    return check


def _judge_sweep(inv: Invocation, check: Callable) -> JudgedSweep:
    """Compose the sweep as Hydra's multirun does, then every job as its sweeper and launcher
    would (the same overrides, in the same order), judging each."""
    from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
    from hydra.core.override_parser.overrides_parser import OverridesParser
    from hydra.types import RunMode
    from omegaconf import OmegaConf, open_dict, read_write

    overrides = [*inv.overrides, "hydra.mode=MULTIRUN"]
    with strict_booleans(), hydra_session(inv) as hydra:
        master = hydra.compose_config("config", overrides, run_mode=RunMode.MULTIRUN,
                                      with_log_configuration=False)
        check(master, _parse_overrides(overrides), preflight=False)  # its jobs are checked
        sweep_dir = _check_dir(_resolved(master, "hydra.sweep.dir"), "hydra.sweep.dir")
        params = [f"{k}={v}" for k, v in (master.hydra.sweeper.get("params") or {}).items()]
        recorded = OmegaConf.to_container(master.hydra.overrides, resolve=False)
        task = [str(o) for o in recorded["task"]]
        parser = OverridesParser.create(config_loader=hydra.config_loader)
        batches = BasicSweeper.split_arguments(parser.parse_overrides([*params, *task]),
                                               master.hydra.sweeper.get("max_batch_size"))
        count = sum(len(b) for b in batches)
        if count > MAX_SWEEP_COMPOSES:
            raise ConfigError(f"a sweep of {count} jobs is more than robodiag judges "
                              f"({MAX_SWEEP_COMPOSES}); split it into several commands")
        jobs: dict[tuple[str, ...], Any] = {}
        num = 0
        for batch in batches:
            for job in batch:
                cfg = hydra.config_loader.load_sweep_config(master, list(job))
                check(cfg, _parse_overrides([*recorded["hydra"], *job]))
                OmegaConf.set_readonly(cfg.hydra, None)  # as Hydra hands it to a launcher
                probe = cfg.copy()
                with read_write(probe.hydra), open_dict(probe.hydra):
                    probe.hydra.job.num = num  # as the launchers number the jobs
                _check_subdir(probe, sweep_dir)
                jobs[tuple(job)] = cfg
                num += 1
        return JudgedSweep(master=master, jobs=jobs)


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
    parsed = _parse_overrides(inv.overrides)
    _check_override_names(parsed)
    launcher = _launcher_choice(parsed)
    sweep = inv.multirun and inv.runs_jobs
    reference = _reference(launcher, inv.multirun, mode="MULTIRUN" if sweep else None)
    check = _judged_check(inv, launcher, reference)
    try:
        if sweep:
            judged_sweep = _judge_sweep(inv, check)
            launcher_ray.check_head_answers(judged_sweep.master.hydra.launcher)
            return judged_sweep
        for overrides in _sweep_variants(parsed):
            variant = _parse_overrides(overrides)
            judged = _compose(inv, overrides, then=lambda node, v=variant: check(node, v))
    except (HydraException, OmegaConfBaseException) as exc:
        raise ConfigError(hydra_error_line(exc)) from None
    except (ValueError, UnicodeDecodeError, OSError) as exc:
        raise ConfigError(f"config cannot be composed: {sanitise(str(exc))}") from None
    # a sweep value without -m is Hydra's to refuse, even one whose values are all the same;
    # without one there is a single variant, the one just judged
    one_run = (not inv.multirun and inv.runs_jobs
               and not any(ov.is_sweep_override() for ov in parsed))
    if one_run:
        _check_dir(_resolved(judged, "hydra.run.dir"), "hydra.run.dir")
        return judged
    return None
