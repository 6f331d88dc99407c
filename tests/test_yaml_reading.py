"""Config files read by libyaml's parser give what OmegaConf's own loader gives."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import yaml

from robodiag.yaml_reading import libyaml_loader, omegaconf_loader, read_configs_with_libyaml

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(not yaml.__with_libyaml__, reason="PyYAML has no C extension")

#: Text where YAML 1.1's implicit types, OmegaConf's float forms and quoting meet.
EDGE_CASES = [
    "a: 1e3\nb: 1.0e-3\nc: .5\nd: -.inf\ne: .nan\nf: 1_000\ng: 0o17\nh: 017\ni: 0x1F\n",
    "a: yes\nb: off\nc: ~\nd: null\ne: 'true'\nf: \"1.0\"\ng: 1999-12-14\nh: 12:30:45\n",
    "a: [1, 2.5, x, {b: c}]\nd:\n  - e\n  - f: ${g}\n  - '${h:i}'\n",
    "j: |\n  two\n  lines\nk: >\n  folded\n  text\n",
    "ünï: cödé\nemoji: \"\\U0001F600\"\ntab: \"a\\tb\"\nempty: ''\n? complex\n: key\n",
    "defaults:\n  - _self_\n  - override hydra/launcher: basic\n  - robot@x.y: null\n",
    "a: &anchor {b: 1}\nc: *anchor\nd: !!str 12\ne: !!float 3\n",
    "out: !!python/object/apply:pathlib.Path [runs, a]\n",  # a constructor OmegaConf adds
    "",
    "# only a comment\n",
]


def _same(a, b) -> bool:
    """Equal values of equal types, keys in the same order (NaN equals NaN)."""
    if type(a) is not type(b):
        return False
    if isinstance(a, dict):
        return list(a) == list(b) and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, float) and math.isnan(a):
        return math.isnan(b)
    return a == b


def _project_yaml() -> list[Path]:
    return sorted(p for folder in ("conf", "plugins", "pipelines", "examples")
                  for p in (ROOT / folder).rglob("*.yaml"))


def test_every_project_config_reads_the_same_with_both_loaders() -> None:
    files = _project_yaml()
    assert len(files) > 40
    for path in files:
        text = path.read_text(encoding="utf-8")
        expected = yaml.load(text, Loader=omegaconf_loader())
        assert _same(yaml.load(text, Loader=libyaml_loader()), expected), path


@pytest.mark.parametrize("text", EDGE_CASES)
def test_edge_cases_read_the_same(text: str) -> None:
    assert _same(yaml.load(text, Loader=libyaml_loader()),
                 yaml.load(text, Loader=omegaconf_loader()))


@pytest.mark.parametrize("text", ["a: 1\na: 2\n", "x:\n  b: 1\n  b: 1\n"])
def test_a_duplicate_key_is_refused_by_both(text: str) -> None:
    for loader in (omegaconf_loader(), libyaml_loader()):
        with pytest.raises(yaml.constructor.ConstructorError, match="found duplicate key"):
            yaml.load(text, Loader=loader)


@pytest.mark.parametrize("text", ["a: [1, 2\n", "a: b: c\n", "a:\n\t- b\n", "- a\nb: c\n"])
def test_malformed_yaml_is_refused_by_both(text: str) -> None:
    for loader in (omegaconf_loader(), libyaml_loader()):
        with pytest.raises(yaml.YAMLError):
            yaml.load(text, Loader=loader)


def test_omegaconf_reads_with_libyaml_once_set(tmp_path: Path) -> None:
    from omegaconf import OmegaConf, _utils

    read_configs_with_libyaml()
    read_configs_with_libyaml()  # once: the original stays the one wrapped
    assert _utils.get_yaml_loader() is libyaml_loader()
    wrapped = vars(_utils)["get_yaml_loader"].__wrapped__
    assert not hasattr(wrapped, "__wrapped__")
    path = tmp_path / "c.yaml"
    path.write_text("a: 1e3\nb: [x, '${a}']\n", encoding="utf-8")
    cfg = OmegaConf.load(path)
    assert cfg.a == 1000.0 and cfg.b[1] == 1000.0
    with pytest.raises(yaml.constructor.ConstructorError):
        OmegaConf.create("a: 1\na: 2\n")


@pytest.mark.parametrize("text, python_reads", [("a: \t1\n", False), ('a: "\\ud800"\n', True)])
def test_the_known_differences_are_those_the_module_names(text: str, python_reads: bool) -> None:
    """Each parser refuses what the other reads, in text no config needs (module doc)."""
    refusing, reading = ((libyaml_loader(), omegaconf_loader()) if python_reads
                         else (omegaconf_loader(), libyaml_loader()))
    with pytest.raises(yaml.YAMLError):
        yaml.load(text, Loader=refusing)
    assert isinstance(yaml.load(text, Loader=reading), dict)
