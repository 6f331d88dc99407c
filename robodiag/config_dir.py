"""The strict read of a user's ``--config-dir``, before Hydra composes anything from it.

Every YAML file is read as strict YAML (UTF-8, no duplicate keys, no alias bombs, nothing that
resolves outside the config dir) and every defaults entry names plain groups and options, so
composing the files cannot hang, crash or read another file.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from robodiag.errors import ConfigError
from robodiag.plain import PLAIN_NAME, PLAIN_PACKAGE, quote, yaml_problem

#: Limits of the strict YAML read of --config-dir files.
MAX_YAML_BYTES = 1 << 20


MAX_YAML_NODES = 200_000


MAX_CONFIG_FILES = 10_000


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
