"""Copies of OmegaConf config nodes, the same as ``copy.deepcopy`` makes them, sooner.

:func:`deep_copy` copies a node as OmegaConf 2.3's ``__deepcopy__`` does, node by node,
without ``copy.deepcopy``'s general machinery; :func:`copy_nodes_with_deep_copy` has
OmegaConf and Hydra's ConfigStore use it for the nodes they copy (building a nested
structured config copies each node into its parent; a composition copies every config it
loads; a job copies its config). tests/test_hydra_run_job.py and tests/test_node_copy.py
compare them with
``copy.deepcopy``.
"""

from __future__ import annotations

import copy
from collections import defaultdict
from functools import cache
from typing import Any

#: The OmegaConf release whose nodes' ``__deepcopy__`` :func:`deep_copy` does node by node;
#: under another one it is ``copy.deepcopy``.
DEEP_COPY_OMEGACONF = "2.3."


def deep_copy(config: Any) -> Any:
    """``copy.deepcopy(config)`` of a config node, the same copy (every node, its metadata,
    flags and resolver cache copied; values shared, as OmegaConf's ``__deepcopy__`` shares
    them) made without ``copy.deepcopy``'s general machinery: a few times faster. A node of
    a kind it does not know is copied by ``copy.deepcopy``."""
    import omegaconf

    if not omegaconf.__version__.startswith(DEEP_COPY_OMEGACONF):
        return copy.deepcopy(config)
    try:
        return _copied(config, config.__dict__["_parent"], _node_kinds())
    except _UnknownNode:
        return copy.deepcopy(config)


class _UnknownNode(Exception):
    """A config node that :func:`deep_copy` leaves to ``copy.deepcopy``."""


@cache
def _node_kinds() -> tuple[tuple[type, ...], tuple[type, ...]]:
    """The container classes and the value-node classes :func:`_copied` copies."""
    from omegaconf import DictConfig, ListConfig, nodes

    values = (nodes.AnyNode, nodes.StringNode, nodes.PathNode, nodes.IntegerNode,
              nodes.BytesNode, nodes.FloatNode, nodes.BooleanNode, nodes.EnumNode)
    return (DictConfig, ListConfig), values


def _copied(node: Any, parent: Any, kinds: tuple[tuple[type, ...], tuple[type, ...]]) -> Any:
    """A copy of `node` under `parent`, as its ``__deepcopy__`` makes it (DictConfig,
    ListConfig and the value nodes of OmegaConf 2.3)."""
    kind = type(node)
    containers, values = kinds
    if kind not in containers and kind not in values:
        raise _UnknownNode(kind.__name__)
    source = node.__dict__
    res = object.__new__(kind)
    attrs = res.__dict__
    attrs.update(source)  # e.g. an EnumNode's enum_type, shared as its __deepcopy__ does
    metadata = object.__new__(type(source["_metadata"]))
    metadata.__dict__.update(source["_metadata"].__dict__)
    if metadata.flags is not None:  # flag name -> True, False or None
        metadata.flags = dict(metadata.flags)
    metadata.resolver_cache = (copy.deepcopy(metadata.resolver_cache)
                               if metadata.resolver_cache else defaultdict(dict))
    attrs["_metadata"] = metadata
    attrs["_parent"] = parent
    if kind in values:
        attrs["_flags_cache"] = None  # a copied value node starts without one
        return res
    attrs["_flags_cache"] = copy.deepcopy(source["_flags_cache"])
    content = source["_content"]
    if isinstance(content, dict):
        attrs["_content"] = {key: _copied(value, res, kinds) for key, value in content.items()}
    elif isinstance(content, list):
        attrs["_content"] = [_copied(value, res, kinds) for value in content]
    return res  # None, a missing value or an interpolation: the text as it is


class _NodeCopying:
    """The ``copy`` module as OmegaConf's containers call it, with :func:`deep_copy` for the
    copy of one node (``copy.deepcopy(node)``, no memo)."""

    def __init__(self, module: Any) -> None:
        self._module = module

    def __getattr__(self, name: str) -> Any:
        return getattr(self._module, name)

    def deepcopy(self, value: Any, memo: dict[int, Any] | None = None) -> Any:
        if memo is None and isinstance(value, _node_class()):
            return deep_copy(value)
        return self._module.deepcopy(value, memo)


@cache
def _node_class() -> type:
    from omegaconf import Node

    return Node


#: The modules whose ``copy.deepcopy`` of a config node :func:`copy_nodes_with_deep_copy`
#: makes :func:`deep_copy`: a node set into another, the first config of a merge, a config
#: Hydra's ConfigStore hands out, a job's config and Hydra's own (``run_job``).
NODE_COPIERS = ("omegaconf.basecontainer", "omegaconf.omegaconf", "hydra.core.config_store",
                "hydra.core.utils")


def copy_nodes_with_deep_copy() -> None:
    """From now on in this process, OmegaConf and Hydra's ConfigStore copy a config node with
    :func:`deep_copy` (the same copy, a few times faster); every other copy is
    ``copy``'s own. Set once, for every thread and composition alike (nothing to restore).
    The command line's tuning (robodiag.command_tuning) applies it."""
    import importlib

    for name in NODE_COPIERS:
        module: Any = importlib.import_module(name)
        if not isinstance(module.copy, _NodeCopying):
            module.copy = _NodeCopying(module.copy)
