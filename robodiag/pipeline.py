"""A pipeline is a map of stage names to stage plugins; its DAG comes from artifact names."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

from robodiag import registry
from robodiag.errors import PipelineError
from robodiag.registry import StageDef

#: Stages every pipeline has, implemented by the core.
BUILTIN_STAGES = {"plugins": "core.plugins", "compare": "core.compare"}


@dataclass(frozen=True)
class PlannedStage:
    """One stage of a run: its name in the pipeline and its plugin definition."""

    name: str
    definition: StageDef


def stage_map(pipeline_stages: Mapping[str, str], pipeline: str) -> dict[str, StageDef]:
    """Resolve each pipeline stage to its registered plugin (clear error if unknown)."""
    resolved: dict[str, StageDef] = {}
    for name, plugin in {**BUILTIN_STAGES, **dict(pipeline_stages)}.items():
        if not isinstance(plugin, str):
            raise PipelineError(
                f"pipeline '{pipeline}': stage '{name}' must name a stage plugin, got {plugin!r}"
            )
        try:
            resolved[name] = registry.get_stage(plugin)
        except registry.ConfigError as exc:
            raise PipelineError(f"pipeline '{pipeline}', stage '{name}': {exc}") from None
    return resolved


def plan(stages: Mapping[str, StageDef], target: str, pipeline: str) -> list[PlannedStage]:
    """`target` and the stages that make what it needs, each once, in topological order.

    Raises PipelineError for an unknown target, a missing or duplicate producer, an artifact
    type mismatch or a cycle, before anything runs.
    """
    if target not in stages:
        raise PipelineError(
            f"pipeline '{pipeline}' has no stage '{target}'; its stages: {', '.join(stages)}"
        )
    producers: dict[str, tuple[str, str]] = {}
    for name, sd in stages.items():
        for artifact, type_name in sd.makes.items():
            if artifact in producers:
                other = producers[artifact][0]
                raise PipelineError(
                    f"pipeline '{pipeline}': artifact '{artifact}' is made by both stage "
                    f"'{other}' and stage '{name}'; keep one"
                )
            producers[artifact] = (name, type_name)

    order: list[PlannedStage] = []
    state: dict[str, str] = {}  # name -> "visiting" | "done"

    def visit(name: str, path: list[str]) -> None:
        if state.get(name) == "done":
            return
        if state.get(name) == "visiting":
            cycle = " -> ".join([*path[path.index(name) :], name])
            raise PipelineError(f"pipeline '{pipeline}' has a cycle: {cycle}")
        state[name] = "visiting"
        sd = stages[name]
        for artifact, type_name in sd.needs.items():
            if artifact not in producers:
                raise PipelineError(
                    f"pipeline '{pipeline}': stage '{name}' needs '{artifact}' but no stage "
                    "makes it; add a stage that makes it to the pipeline"
                )
            producer, made_type = producers[artifact]
            if made_type != type_name:
                raise PipelineError(
                    f"pipeline '{pipeline}': stage '{name}' needs '{artifact}' as {type_name}, "
                    f"but stage '{producer}' makes it as {made_type}"
                )
            visit(producer, [*path, name])
        state[name] = "done"
        order.append(PlannedStage(name, sd))

    visit(target, [])
    return order
