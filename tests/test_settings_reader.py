"""The core's settings reader: nested settings, field types, unknown keys at any depth."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import pytest
from omegaconf import OmegaConf

from robodiag.errors import ConfigError
from robodiag.settings import read_settings


@dataclass
class Inner:
    count: int = 3
    share: float = 0.5


@dataclass
class Outer:
    name: str = "a"
    flag: bool = False
    limit: float | None = None
    names: list[str] = field(default_factory=list)
    pair: tuple[int, int] = (1, 2)
    mode: Literal["fast", "slow"] = "fast"
    weights: dict[str, float] = field(default_factory=dict)
    inner: Inner = field(default_factory=Inner)
    maybe: Inner | None = None


def test_absent_keys_take_the_dataclass_defaults() -> None:
    assert read_settings(None, Outer, "g") == Outer()
    assert read_settings({}, Outer, "g") == Outer()
    done = Outer(name="b")
    assert read_settings(done, Outer, "g") is done


def test_values_are_checked_and_nested_settings_built() -> None:
    node = OmegaConf.create({"limit": 2, "names": ["x"], "pair": [3, 4], "mode": "slow",
                             "weights": {"a": 1}, "inner": {"count": 5}, "maybe": {}})
    got = read_settings(node, Outer, "g")
    assert got.limit == 2.0 and isinstance(got.limit, float)
    assert got.pair == (3, 4) and got.mode == "slow" and got.weights == {"a": 1.0}
    assert got.inner == Inner(count=5) and got.maybe == Inner()


@pytest.mark.parametrize(("node", "message"), [
    ({"nme": "b"}, r"unknown key 'g.nme'; allowed: flag, inner, limit, maybe, mode, name"),
    ({"inner": {"cnt": 1}}, r"unknown key 'g.inner.cnt'; allowed: count, share"),
    ({"maybe": {"cnt": 1}}, r"unknown key 'g.maybe.cnt'"),
    ({"flag": 1}, r"g.flag: expected bool, got 1"),
    ({"inner": {"count": True}}, r"g.inner.count: expected int, got True"),
    ({"inner": {"count": 2.5}}, r"g.inner.count: expected int, got 2.5"),
    ({"limit": "high"}, r"g.limit: expected float \| null, got 'high'"),
    ({"names": ["x", 3]}, r"g.names\[1\]: expected str, got 3"),
    ({"pair": [1]}, r"g.pair: expected tuple\[int, int\], got \[1\]"),
    ({"mode": "medium"}, r"g.mode: expected 'fast' \| 'slow', got 'medium'"),
    ({"weights": {"a": "x"}}, r"g.weights.a: expected float, got 'x'"),
    ([1, 2], r"g: expected a mapping of settings"),
])
def test_a_bad_node_is_one_line_naming_the_key(node, message) -> None:
    with pytest.raises(ConfigError, match=message) as err:
        read_settings(node, Outer, "g")
    assert "\n" not in str(err.value)
