"""The structured-config schemas accept every shipped config, name typos, and the parsers
accept schema-filled nodes (null = default)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf
from omegaconf.errors import ConfigKeyError

from robodiag.robot import load_robot, plan
from robodiag.robot.schema import SCHEMAS, robot_schema

CONF = Path(__file__).resolve().parents[1] / "conf"


def _schemas() -> dict[str, type]:
    from robodiag import registry

    groups = {n: g.schema for n, g in registry.groups().items() if g.schema is not None}
    return {"task": SCHEMAS["task"], **groups}


def test_shipped_configs_fit_their_schema() -> None:
    """Every YAML option of every settings group (core and installed plugins) fits its schema."""
    from robodiag.schema import config_dirs

    checked = set()
    for group, schema in _schemas().items():
        for root in config_dirs():
            for path in sorted((root / group).glob("*.yaml")):
                node = OmegaConf.load(path)
                node.pop("defaults", None)
                OmegaConf.merge(OmegaConf.structured(schema), node)
                checked.add(group)
    assert {"task", "sensors", "fault", "spc"} <= checked


@pytest.mark.parametrize(
    ("robot", "task"), [("beagle2", "beagle2_deploy"), ("delta_drv90l", "delta_pick_place")]
)
def test_schema_filled_nodes_build_the_same_robot_and_motion(robot: str, task: str) -> None:
    raw = OmegaConf.load(CONF / "robot" / f"{robot}.yaml").robot
    filled = OmegaConf.merge(OmegaConf.structured(robot_schema()), raw)
    a, b = load_robot(raw), load_robot(filled)
    q = np.random.default_rng(0).uniform(-1, 1, (20, a.n_joints))
    np.testing.assert_array_equal(a.rnea(q, q, q), b.rnea(q, q, q))
    task_raw = OmegaConf.load(CONF / "task" / f"{task}.yaml")
    task_filled = OmegaConf.merge(OmegaConf.structured(SCHEMAS["task"]), task_raw)
    np.testing.assert_array_equal(plan(a, task_raw).q, plan(b, task_filled).q)


def test_schema_names_a_typo() -> None:
    with pytest.raises(ConfigKeyError, match="cycels"):
        OmegaConf.merge(OmegaConf.structured(_schemas()["acquire"]), {"cycels": 3})
    with pytest.raises(ConfigKeyError, match="masss"):
        OmegaConf.merge(OmegaConf.structured(robot_schema()), {"joints": [{"masss": 3}]})
