"""What the gate takes as plain, and how its error lines quote a value.

Plain names and packages (``[A-Za-z0-9_-]``, dotted), configs without any key through which
Hydra or OmegaConf could import and call code, and short printable tokens for error lines: a
config value can be a file's text, which an error line never shows.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING, Any, cast

from robodiag.errors import ConfigError

if TYPE_CHECKING:
    from omegaconf import DictConfig, ListConfig

PLAIN_NAME = re.compile(r"^[A-Za-z0-9_-]+$")


PLAIN_PACKAGE = re.compile(r"^[A-Za-z0-9_]+(\.[A-Za-z0-9_]+)*$")


#: Keys through which Hydra or OmegaConf could import and call arbitrary code.
CALLABLE_KEYS = ("_target_", "_partial_", "_args_", "_recursive_", "_convert_", "()")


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


def yaml_problem(exc: Exception) -> str:
    """What a YAML parser found wrong and where (line, column), without the file's text."""
    problem = " ".join(str(getattr(exc, "problem", None) or "cannot be parsed").split())
    mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return sanitise(problem, 80) + where


def as_dict(node: DictConfig, resolve: bool = True) -> dict[str, Any]:
    """A mapping config node as plain dicts and lists (interpolations resolved unless
    `resolve` is false)."""
    from omegaconf import OmegaConf

    return cast("dict[str, Any]", OmegaConf.to_container(node, resolve=resolve))


def as_list(node: ListConfig, resolve: bool = True) -> list[Any]:
    """A sequence config node as plain lists and dicts (interpolations resolved unless
    `resolve` is false)."""
    from omegaconf import OmegaConf

    return cast("list[Any]", OmegaConf.to_container(node, resolve=resolve))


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
