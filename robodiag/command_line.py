"""robodiag's command line, parsed exactly: Hydra's flags (no abbreviations) and the overrides.

Flags that would reach code or leave the project's config (``-cp``, ``-cn``,
``--experimental-rerun``, shell completion) are refused; what passes is handed to Hydra as a
canonical command line (:meth:`Invocation.argv`).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from robodiag.errors import ConfigError
from robodiag.plain import PLAIN_PACKAGE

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
