"""Every default is written once: in its settings dataclass (or a component's constructor).

For the settings groups the checker looks for a default written a second time: a YAML preset
or robot file that sets a key to the value its dataclass already gives it, a function
signature that gives a parameter of that name a literal default, or a ``.get("<key>", <literal>)``
fallback. For the classifiers the constructor is the one source: no YAML option repeats a
constructor default. The checker is run on the repository (no finding) and on planted
repeats (each found), so the test fails if a default is written twice.
"""

from __future__ import annotations

import ast
import functools
import inspect
import re
from dataclasses import MISSING, fields, is_dataclass
from pathlib import Path
from typing import Any

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
SOURCES = (ROOT / "robodiag", ROOT / "plugins")

#: the keys the project promises are written once: (group, key) -> the settings dataclass
NAMED = {
    ("spc", "center_ewma"): ("robodiag_spc.settings", "SpcSettings"),
    ("acquire", "cycles"): ("robodiag_sim.settings", "AcquireSettings"),
    ("tracking", "backend"): ("robodiag.schema", "TrackingSchema"),
}


def _schema(module: str, name: str) -> type:
    import importlib

    return getattr(importlib.import_module(module), name)


def _default(schema: type, key: str) -> Any:
    field = {f.name: f for f in fields(schema)}[key]
    if field.default is not MISSING:
        return field.default
    assert field.default_factory is not MISSING, f"{schema.__name__}.{key} has no default"
    return field.default_factory()


def _yaml_files(dirs: list[Path]) -> list[tuple[Path, Path]]:
    return [(d, p) for d in dirs if d.is_dir() for p in sorted(d.rglob("*.yaml"))]


def _placed(root: Path, path: Path) -> dict[str, Any]:
    """A YAML file's content placed at its config path (``# @package _global_`` or its group)."""
    text = path.read_text()
    data = yaml.safe_load(text) or {}
    if not isinstance(data, dict):
        return {}
    data = {k: v for k, v in data.items() if k != "defaults"}
    header = re.search(r"^#\s*@package\s+(\S+)", text, re.M)
    package = header.group(1) if header else ".".join(path.relative_to(root).parent.parts)
    if package in ("_global_", ""):
        return data
    for part in reversed(package.split(".")):
        data = {part: data}
    return data


def _leaves(node: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(node, dict):
        return {prefix: node}
    out: dict[str, Any] = {prefix: node} if prefix else {}
    for key, value in node.items():
        out.update(_leaves(value, f"{prefix}.{key}" if prefix else str(key)))
    return out


def _schema_defaults(schema: type, prefix: str) -> dict[str, Any]:
    """Dotted path -> default of every field of a settings dataclass (nested ones too)."""
    out: dict[str, Any] = {}
    for f in fields(schema):
        path = f"{prefix}.{f.name}"
        default = f.default if f.default is not MISSING else (
            f.default_factory() if f.default_factory is not MISSING else MISSING)
        if default is MISSING:
            continue
        if is_dataclass(default):
            out.update(_schema_defaults(type(default), path))
        else:
            out[path] = default
    return out


def repeated_in_yaml(defaults: dict[str, Any], dirs: list[Path]) -> list[str]:
    """`file: key = value` for every YAML that sets a dotted key to its default."""
    found = []
    for root, path in _yaml_files(dirs):
        for key, value in _leaves(_placed(root, path)).items():
            if key in defaults and value == defaults[key] and type(value) is type(defaults[key]):
                found.append(f"{path.relative_to(root.parent)}: {key} = {value!r}")
    return found


@functools.cache
def _nodes(path: Path) -> tuple[ast.AST, ...]:
    """Every function definition and call of a Python file (parsed once per test session)."""
    tree = ast.parse(path.read_text(), str(path))
    return tuple(n for n in ast.walk(tree)
                 if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Call)))


def _same(node: ast.expr, default: Any) -> bool:
    return (isinstance(node, ast.Constant) and node.value == default
            and type(node.value) is type(default))


def repeated_in_code(defaults: dict[str, Any], files: Any) -> list[str]:
    """`file:line` of a parameter named like a key whose literal default is the key's default,
    or of a ``.get("<key>", <the default>)`` fallback."""
    found = []
    for path in files:
        for node in _nodes(path):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                args = node.args
                positional = args.posonlyargs + args.args
                pairs = list(zip(positional[len(positional) - len(args.defaults):],
                                 args.defaults, strict=True))
                pairs += [(a, d) for a, d in zip(args.kwonlyargs, args.kw_defaults, strict=True)
                          if d is not None]
                for arg, default in pairs:
                    if arg.arg in defaults and _same(default, defaults[arg.arg]):
                        found.append(f"{path}:{default.lineno}: {arg.arg}={default.value!r}")
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                  and node.func.attr == "get" and len(node.args) == 2
                  and isinstance(node.args[0], ast.Constant) and node.args[0].value in defaults
                  and _same(node.args[1], defaults[node.args[0].value])):
                found.append(f"{path}:{node.lineno}: .get({node.args[0].value!r}, "
                             f"{node.args[1].value!r})")
    return found


@functools.cache
def _python_files() -> tuple[Path, ...]:
    return tuple(p for d in SOURCES for p in sorted(d.rglob("*.py")))


def _settings_groups() -> dict[str, type]:
    from robodiag import registry
    from robodiag.schema import RobodiagSchema

    groups = {name: g.schema for name, g in registry.groups().items() if g.schema is not None}
    for f in fields(RobodiagSchema):
        default = f.default_factory() if f.default_factory is not MISSING else None
        if is_dataclass(default):
            groups[f.name] = type(default)
    return groups


def _all_defaults() -> dict[str, Any]:
    from robodiag.schema import RobodiagSchema

    out: dict[str, Any] = {f.name: f.default for f in fields(RobodiagSchema)
                           if f.default is not MISSING and f.default is not None}
    for name, schema in _settings_groups().items():
        out.update(_schema_defaults(schema, name))
    return out


def _config_dirs() -> list[Path]:
    from robodiag.schema import config_dirs

    return config_dirs()


@pytest.mark.parametrize(("group", "key"), sorted(NAMED))
def test_named_default_is_held_by_its_dataclass_only(group: str, key: str) -> None:
    schema = _schema(*NAMED[(group, key)])
    default = _default(schema, key)
    assert _settings_groups()[group] is schema
    assert not repeated_in_yaml({f"{group}.{key}": default}, _config_dirs())
    assert not repeated_in_code({key: default}, _python_files())


def test_the_four_defaults_are_found_once_by_grep() -> None:
    """The literal line that gives each default is in the repository exactly once."""
    patterns = {
        "spc.center_ewma": r"^\s*center_ewma\s*:.*=\s*None\b|^\s*center_ewma\s*:\s*null\b",
        "acquire.cycles": r"^\s*cycles\s*(:\s*int\s*=|:)\s*4\b",
        "tracking.backend": r"^\s*backend\s*(:\s*str\s*=|:)\s*['\"]?sqlite\b"
                            r"|['\"]backend['\"]\s*,\s*['\"]sqlite",
    }
    files = [p for p in [*_python_files(), *(ROOT / "conf").rglob("*.yaml"),
                         *(ROOT / "plugins").rglob("*.yaml"), *(ROOT / "pipelines").rglob("*.yaml")]
             if "outputs" not in p.parts]
    for name, pattern in patterns.items():
        rx = re.compile(pattern, re.M)
        hits = [f"{p.relative_to(ROOT)}:{p.read_text()[:m.start()].count(chr(10)) + 1}"
                for p in files for m in rx.finditer(p.read_text())]
        assert len(hits) == 1, f"{name}: {hits}"


def test_no_preset_repeats_a_settings_default() -> None:
    assert repeated_in_yaml(_all_defaults(), _config_dirs()) == []


def test_no_classifier_option_repeats_a_constructor_default() -> None:
    from robodiag import registry

    defaults = {}
    for name in registry.names("classifier"):
        for param in registry.parameters("classifier", name).values():
            if param.default is not inspect.Parameter.empty:
                defaults[(name, param.name)] = param.default
    assert defaults[("svm_ovo", "C")] == 10.0  # the constructors hold the parameters
    found = []
    for _root, path in _yaml_files([d / "classifier" for d in _config_dirs()]):
        node = yaml.safe_load(path.read_text()) or {}
        for key, value in node.items():
            if (node.get("name"), key) in defaults and defaults[(node.get("name"), key)] == value:
                found.append(f"{path}: {key} = {value!r}")
    assert found == []


def test_the_checker_finds_a_default_written_twice(tmp_path: Path) -> None:
    """Planted repeats of each kind are found (the checks above can fail)."""
    conf = tmp_path / "conf"
    (conf / "spc").mkdir(parents=True)
    (conf / "spc" / "again.yaml").write_text("judge: xbar_r\ncenter_ewma: null\n")
    (conf / "robot").mkdir()
    (conf / "robot" / "arm.yaml").write_text("# @package _global_\nacquire:\n  cycles: 4\n"
                                             "tracking: {backend: sqlite}\n")
    defaults = _all_defaults()
    found = repeated_in_yaml(defaults, [conf])
    assert any("spc.center_ewma = None" in f for f in found)
    assert any("acquire.cycles = 4" in f for f in found)
    assert any("tracking.backend = 'sqlite'" in f for f in found)
    (conf / "spc" / "other.yaml").write_text("center_ewma: 0.1\n")  # an override is fine
    assert not any("other.yaml" in f for f in repeated_in_yaml(defaults, [conf]))
    code = tmp_path / "stage.py"
    code.write_text("def monitor(y, center_ewma=None):\n    return y\n\n"
                    "def store(cfg):\n    return cfg.get('backend', 'sqlite')\n\n"
                    "def ok(y, center_ewma=Settings.center_ewma, backend='none'):\n"
                    "    return y\n")
    found = repeated_in_code({"center_ewma": None, "backend": "sqlite"}, [code])
    assert [f.split(": ", 1)[1] for f in found] == ["center_ewma=None", ".get('backend', 'sqlite')"]
