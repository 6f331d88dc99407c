"""robodiag.config_yaml writes what ``OmegaConf.to_yaml`` writes, byte for byte: on the
project's configs, and on generated configs both emitters are given."""

from __future__ import annotations

import random
from typing import Any

import pytest
import yaml
from omegaconf import OmegaConf, open_dict

from robodiag.config_yaml import _dumpers, libyaml_writes_alike, node_yaml, yaml_text

needs_libyaml = pytest.mark.skipif(_dumpers()[1] is None, reason="PyYAML without libyaml")


def _dump(container: Any, dumper: Any) -> str:
    return str(yaml.dump(container, default_flow_style=False, allow_unicode=True,
                         sort_keys=False, Dumper=dumper))


@pytest.mark.parametrize("overrides", [["+robot=delta_drv90l", "+stage=acquire"],
                                       ["+robot=beagle2", "+stage=detect", "robot.unit=u1"]])
def test_project_configs_as_omegaconf_writes_them(overrides: list[str]) -> None:
    from robodiag.hydra_runtime import compose
    from robodiag.plain import as_dict

    cfg = compose(None, overrides)
    hydra = OmegaConf.masked_copy(cfg, "hydra")
    with open_dict(cfg):
        del cfg["hydra"]
    resolved = as_dict(cfg)
    for node in (cfg, hydra, cfg.robot):
        assert node_yaml(node) == OmegaConf.to_yaml(node)
    assert yaml_text(resolved) == OmegaConf.to_yaml(OmegaConf.create(resolved))
    assert libyaml_writes_alike(resolved)  # the fast path is the one compared
    assert libyaml_writes_alike(OmegaConf.to_container(cfg, enum_to_str=True))


#: Text either emitter has to quote, escape or fold with care.
TRICKY = ["", " ", "-", "- a", "? x", ": x", "a: b", "a:b", "#x", "a #b", "---", "...", "'",
          '"', "a'b", "true", "null", "~", "1", "1.5", "1e3", ".inf", "0x1F", "yes", "No", "010",
          "+1", "@x", "`x", "%x", "!x", "&a", "*a", "|", ">", "[", "]", "{", "}", ",", "a,b",
          "a b ", " a", "a  b", "x" * 130, " ".join(["word"] * 40), "${a.b}", "???"]


def _text(rng: random.Random, size: int) -> str:
    pick = rng.random()
    if pick < 0.4:
        return rng.choice(TRICKY)
    text = "".join(chr(rng.randint(0x20, 0x7E)) for _ in range(rng.randint(0, size)))
    return text + " " + rng.choice(TRICKY) if pick < 0.6 else text


def _scalar(rng: random.Random) -> Any:
    return rng.choice([
        lambda: _text(rng, 120), lambda: rng.randint(-10**12, 10**12),
        lambda: rng.choice([0.0, -0.0, 1e-5, 2.5, 1e300, float("inf"), float("nan"),
                            rng.uniform(-1e6, 1e6)]),
        lambda: rng.random() < 0.5, lambda: None])()


def _key(rng: random.Random) -> Any:
    if rng.random() < 0.1:
        return rng.randint(-5, 10**6)
    key = _text(rng, 40)
    return key if 0 < len(key) <= 100 else "k" * rng.randint(1, 100)


def _tree(rng: random.Random, depth: int) -> Any:
    if depth > 4 or rng.random() < 0.4:
        return _scalar(rng)
    if rng.random() < 0.3:
        return [_tree(rng, depth + 1) for _ in range(rng.randint(0, 4))]
    return {_key(rng): _tree(rng, depth + 1) for _ in range(rng.randint(0, 5))}


@needs_libyaml
def test_generated_configs_written_alike_by_both_emitters() -> None:
    python, fast = _dumpers()
    rng = random.Random(20261221)
    for _ in range(150):
        container = {_key(rng): _tree(rng, 1) for _ in range(rng.randint(1, 6))}
        assert libyaml_writes_alike(container)
        assert _dump(container, fast) == _dump(container, python), container


@needs_libyaml
@pytest.mark.parametrize("container", [
    {"k" * 123: 1}, {"a": {"k" * 127: "v"}}, {"": 1}, {"emoji": "\U0001f600"}])
def test_what_the_emitters_write_differently_goes_to_omegaconfs(container: Any) -> None:
    python, fast = _dumpers()
    assert _dump(container, fast) != _dump(container, python)  # why it is refused
    assert not libyaml_writes_alike(container)
    assert yaml_text(container) == _dump(container, python)


def test_other_containers_go_to_omegaconfs() -> None:
    shared = {"x": 1}
    for container in ({"a": shared, "b": shared}, {"a": (1, 2)}, {"a": b"bytes"},
                      {1.5: "float key"}, {"tab": "a\tb"}, {"break": "a\nb"}, ["a list"]):
        assert not libyaml_writes_alike(container)
    from omegaconf import OmegaConf

    twice = {"a": shared, "b": shared}  # written twice, no alias, as OmegaConf writes it
    assert yaml_text(twice) == OmegaConf.to_yaml(OmegaConf.create(twice))


def test_an_enum_is_written_by_its_name_as_omegaconf_writes_it() -> None:
    from enum import Enum

    from omegaconf import OmegaConf

    from robodiag.config_yaml import yaml_text

    class Colour(Enum):
        RED = 1

    node = OmegaConf.create({"a": Colour.RED, "b": [Colour.RED, 2], "c": {"d": "x"}})
    assert yaml_text(OmegaConf.to_container(node)) == OmegaConf.to_yaml(node)
