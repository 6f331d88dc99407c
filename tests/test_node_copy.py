"""Configs built and composed while OmegaConf and Hydra copy nodes with ``deep_copy`` are
the ones they build with ``copy.deepcopy``."""

from __future__ import annotations

import copy
import importlib
from typing import Any

import pytest
from omegaconf import DictConfig, ListConfig, OmegaConf

from robodiag import node_copy


def _tree(node: Any, parent: Any = None) -> Any:
    """Everything a node holds: its kind, metadata (the clock's ``now`` left out of its
    resolver cache), parent (the container above it in the tree) and value or children,
    recursively."""
    attrs = node.__dict__
    assert attrs["_parent"] is parent
    meta = dict(vars(attrs["_metadata"]))
    meta["resolver_cache"] = {name: cached for name, cached in
                              (meta.get("resolver_cache") or {}).items() if name != "now"}
    content: Any
    if isinstance(node, DictConfig | ListConfig):
        raw = attrs["_content"]
        if isinstance(raw, dict):
            content = {k: _tree(v, node) for k, v in raw.items()}
        elif isinstance(raw, list):
            content = [_tree(v, node) for v in raw]
        else:
            content = raw
    else:
        content = attrs["_val"]
    return type(node), repr(meta), content


@pytest.fixture
def counted(monkeypatch) -> list[int]:
    """The calls of deep_copy, counted (node_copy set up as robodiag sets it)."""
    node_copy.copy_nodes_with_deep_copy()
    calls: list[int] = []
    real = node_copy.deep_copy

    def deep_copy(node: Any) -> Any:
        calls.append(1)
        return real(node)

    monkeypatch.setattr(node_copy, "deep_copy", deep_copy)
    return calls


def _plain_copies(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in node_copy.NODE_COPIERS:
        monkeypatch.setattr(importlib.import_module(name), "copy", copy)


def test_every_stored_schema_is_built_alike(counted, monkeypatch) -> None:
    from robodiag import registry
    from robodiag.schema import TrackingSchema, root_schema

    schemas = [root_schema(), TrackingSchema,
               *(g.schema for g in registry.groups().values() if g.schema is not None)]
    assert len(schemas) > 10
    fast = [OmegaConf.structured(schema) for schema in schemas]
    assert len(counted) > 100  # the nested nodes were copied by deep_copy
    with monkeypatch.context() as m:
        _plain_copies(m)
        plain = [OmegaConf.structured(schema) for schema in schemas]
    for a, b, schema in zip(fast, plain, schemas, strict=True):
        assert _tree(a) == _tree(b), schema


def test_a_composition_is_the_same(counted, monkeypatch) -> None:
    from robodiag.testing import compose

    overrides = ["+robot=delta_drv90l", "+stage=diagnose", "classifier=svm_ovo"]
    fast = compose(overrides)
    assert len(counted) > 20  # ConfigStore hand-outs, merges, nodes set into others
    with monkeypatch.context() as m:
        _plain_copies(m)
        plain = compose(overrides)
    assert _tree(fast) == _tree(plain)


def test_a_node_set_into_another_is_a_copy(counted) -> None:
    source = OmegaConf.create({"a": {"b": [1, {"c": "${x}"}]}, "x": 2})
    target = OmegaConf.create({})
    target.y = source.a  # OmegaConf copies a node that already has a parent
    assert counted
    assert _tree(target.y, target)[2] == _tree(source.a, source)[2]
    target.y.b[0] = 5
    assert source.a.b[0] == 1


def test_set_once() -> None:
    from omegaconf import basecontainer

    node_copy.copy_nodes_with_deep_copy()
    wrapper: Any = basecontainer.copy
    node_copy.copy_nodes_with_deep_copy()
    assert basecontainer.copy is wrapper and wrapper._module is copy
