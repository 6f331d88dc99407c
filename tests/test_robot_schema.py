"""The structured-config schemas accept every shipped config, name typos, and the parsers
accept schema-filled nodes (null = default)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from omegaconf import OmegaConf
from omegaconf.errors import ConfigKeyError

from robodiag.robot import load_robot, plan
from robodiag.robot.schema import SCHEMAS

CONF = Path(__file__).resolve().parents[1] / "conf"


@pytest.mark.parametrize("group", ["task", "sensors", "fault", "acquire"])
def test_shipped_configs_fit_their_schema(group: str) -> None:
    files = sorted((CONF / group).glob("*.yaml"))
    assert files
    for path in files:
        OmegaConf.merge(OmegaConf.structured(SCHEMAS[group]), OmegaConf.load(path))


@pytest.mark.parametrize(
    ("robot", "task"), [("beagle2", "beagle2_deploy"), ("delta_drv90l", "delta_pick_place")]
)
def test_schema_filled_nodes_build_the_same_robot_and_motion(robot: str, task: str) -> None:
    raw = OmegaConf.load(CONF / "robot" / f"{robot}.yaml").robot
    filled = OmegaConf.merge(OmegaConf.structured(SCHEMAS["robot"]), raw)
    a, b = load_robot(raw), load_robot(filled)
    q = np.random.default_rng(0).uniform(-1, 1, (20, a.n_joints))
    np.testing.assert_array_equal(a.rnea(q, q, q), b.rnea(q, q, q))
    task_raw = OmegaConf.load(CONF / "task" / f"{task}.yaml")
    task_filled = OmegaConf.merge(OmegaConf.structured(SCHEMAS["task"]), task_raw)
    np.testing.assert_array_equal(plan(a, task_raw).q, plan(b, task_filled).q)


def test_schema_names_a_typo() -> None:
    with pytest.raises(ConfigKeyError, match="cycels"):
        OmegaConf.merge(OmegaConf.structured(SCHEMAS["acquire"]), {"cycels": 3})
    with pytest.raises(ConfigKeyError, match="masss"):
        OmegaConf.merge(OmegaConf.structured(SCHEMAS["robot"]), {"joints": [{"masss": 3}]})
