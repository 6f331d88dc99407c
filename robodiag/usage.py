"""``python -m robodiag --help``: robodiag's own usage, from the installed configs and plugins."""

from __future__ import annotations

import textwrap
from typing import Any

WIDTH = 100

EXAMPLES = """\
python -m robodiag +robot=beagle2 +stage=detect            FPDE: detect and isolate faults
python -m robodiag +robot=beagle2 +stage=report            the fault report (Table 2)
python -m robodiag +robot=delta_drv90l +stage=detect       SPC detection on the 6-axis arm
python -m robodiag +robot=delta_drv90l +stage=health       health indices and fuzzy RHI
python -m robodiag -m +robot=delta_drv90l +stage=detect fault=none,friction_j5
python -m robodiag +stage=compare compare.robot=beagle2    leaderboard of tracked runs
python -m robodiag +stage=plugins                          every plugin by kind
python -m robodiag +robot=beagle2 +stage=detect --cfg job  print the composed config"""


def _wrapped(label: str, names: list[str]) -> str:
    body = ", ".join(names) or "none"
    return textwrap.fill(body, WIDTH, initial_indent=f"  {label:<10}",
                         subsequent_indent=" " * 12)


def settings_text(only: list[str] | None = None) -> str:
    """The settings of every settings group (or of the groups in `only`, component groups
    too), from their dataclasses and the components' constructors."""
    from robodiag import registry
    from robodiag.settings_help import component_help, group_help, settings_groups

    groups = settings_groups()
    kinds = {name: g.kind for name, g in registry.groups().items() if g.kind is not None}
    lines: list[str] = []
    for name in only or list(groups):
        if lines:
            lines.append("")
        if name in groups:
            lines += group_help(name, groups[name], WIDTH)
        elif name in kinds:
            lines += component_help(name, str(kinds[name]), WIDTH)
    return "\n".join(lines)


def usage(composed: Any, loader: Any, only: list[str] | None = None) -> str:
    """The help text for a composed config (its pipeline's stages) and Hydra's config loader;
    with `only` (group names), the settings of those groups alone."""
    if only:
        return settings_text(only)
    robot = composed.get("robot")
    pipeline = composed.get("pipeline") or {}
    stages = list((pipeline.get("stages") or {}).keys())
    groups = sorted(g for g in loader.list_groups("") if g not in ("hydra", "robot", "stage"))
    lines = [
        "usage: python -m robodiag +robot=<robot> +stage=<stage> [group=option ...] "
        "[key=value ...]",
        "       python -m robodiag -m ... a,b,c     (a sweep: one job per value)",
        "",
        "robodiag tells whether a robot is faulty, which part, and how healthy it is.",
        "",
        _wrapped("robots", loader.get_group_options("robot")),
    ]
    if robot is not None:
        name = robot.get("name", "?")
        lines.append(_wrapped("stages", stages))
        lines.append(f"{'':12}(pipeline '{pipeline.get('name')}' of robot '{name}'; "
                     "+stage=X runs X and what it needs)")
    else:
        lines.append("  stages    add +robot=<robot> to --help to list its pipeline's stages")
        lines.append(f"{'':12}(+stage=plugins and +stage=compare need no robot)")
    lines += [
        _wrapped("groups", groups),
        f"{'':12}swap a part with group=option; `+stage=plugins` lists every component",
        "",
        "options: -m/--multirun (sweep), --cfg job|hydra|all (print the config), "
        "--config-dir DIR",
        "         (your own robots and pipelines), fail_on_fault=true (exit 3 on a fault), "
        "force=true",
        "exit codes: 0 ok, 2 bad input, 1 internal error, 3 fault detected, 130/143 interrupted",
        "",
        "examples:",
        *("  " + line for line in EXAMPLES.splitlines()),
        "",
        "settings of every group: group.key  type = default  meaning (set one with "
        "group.key=value;",
        "a component group's parameters: +stage=plugins)",
        "",
        settings_text(),
    ]
    return "\n".join(lines)


def print_usage(inv: Any) -> None:
    """Compose the config of `inv` (robot and pipeline, if given) and print the usage."""
    from robodiag.guard import compose_with

    compose_with(inv, lambda cfg, loader: print(usage(cfg, loader)))
