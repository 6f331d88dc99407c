"""A judged config's job runs with Hydra's own ``run_job``, as the command tunes it (node
copies by robodiag.node_copy, saved configs by robodiag.config_yaml) and as Hydra ships it:
the same saved configs, the same config for the task and in Hydra's global state, the same
working dir and return."""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any

import pytest
from omegaconf import OmegaConf


@pytest.fixture(scope="module")
def composed(tmp_path_factory: pytest.TempPathFactory) -> Any:
    from robodiag.hydra_runtime import compose

    run_dir = tmp_path_factory.mktemp("job") / "run"
    return compose(None, ["+robot=beagle2", "+stage=detect", f"hydra.run.dir={run_dir}",
                          "+hydra.job.env_set.ROBODIAG_TEST_JOB=set"])


def _hydras_save_config(cfg: Any, filename: str, output_dir: Path) -> None:
    """``hydra.core.utils._save_config`` as Hydra 1.3 ships it."""
    output_dir.mkdir(parents=True, exist_ok=True)
    with open(str(output_dir / filename), "w", encoding="utf-8") as file:
        file.write(OmegaConf.to_yaml(cfg))


def _run(cfg: Any, chdir: bool, fail: bool) -> dict[str, Any]:
    """Run a recording task on `cfg` through Hydra's run_job; what it saw and left."""
    from hydra._internal.callbacks import Callbacks
    from hydra.core.hydra_config import HydraConfig
    from hydra.core.utils import run_job
    from hydra.types import HydraContext
    from omegaconf import open_dict, read_write

    from robodiag.hydra_runtime import hydra_session

    with read_write(cfg.hydra), open_dict(cfg.hydra):
        cfg.hydra.job.chdir = chdir
    seen: dict[str, Any] = {}

    def task(task_cfg: Any) -> str:
        hydra_cfg = HydraConfig.get()
        seen.update(task=OmegaConf.to_yaml(task_cfg), type=OmegaConf.get_type(task_cfg),
                    struct=OmegaConf.is_struct(task_cfg), hydra="hydra" in task_cfg,
                    hydra_cfg=OmegaConf.to_yaml(hydra_cfg), cwd=os.getcwd(),
                    output_dir=hydra_cfg.runtime.output_dir,
                    env=os.environ.get("ROBODIAG_TEST_JOB"),
                    interpolated=hydra_cfg.help.app_name)  # ${hydra.job.name}
        if fail:
            raise ValueError("the task failed")
        return "done"

    before, cwd = HydraConfig.instance().cfg, os.getcwd()
    with hydra_session(None) as hydra:
        context = HydraContext(config_loader=hydra.config_loader, callbacks=Callbacks(cfg))
        ret = run_job(hydra_context=context, task_function=task, config=cfg,
                      job_dir_key="hydra.run.dir", job_subdir_key=None)
    assert HydraConfig.instance().cfg is before and os.getcwd() == cwd  # both put back
    saved = Path(cfg.hydra.runtime.output_dir) / ".hydra"
    files = {p.name: p.read_text() for p in sorted(saved.iterdir())}
    for path in saved.iterdir():
        path.unlink()
    value = ret.return_value if ret.status.name == "COMPLETED" else repr(ret._return_value)
    return {"seen": seen, "files": files, "status": ret.status.name, "value": value,
            "cfg": OmegaConf.to_yaml(ret.cfg), "hydra_cfg": OmegaConf.to_yaml(ret.hydra_cfg),
            "overrides": ret.overrides, "working_dir": ret.working_dir,
            "task_name": ret.task_name, "config": OmegaConf.to_yaml(cfg)}


@pytest.mark.parametrize(("chdir", "fail"), [(False, False), (True, True)])
def test_the_tuned_job_is_hydras(composed: Any, chdir: bool, fail: bool,
                                 monkeypatch: pytest.MonkeyPatch) -> None:
    import hydra.core.utils as utils

    from robodiag.command_tuning import tune_for_command
    from robodiag.config_yaml import save_node
    from robodiag.node_copy import _NodeCopying

    tune_for_command()  # as the command's process is (a no-op where the suite's already is)
    assert utils._save_config is save_node and isinstance(utils.copy, _NodeCopying)
    ours = _run(copy.deepcopy(composed), chdir, fail)
    monkeypatch.setattr(utils, "_save_config", _hydras_save_config)
    monkeypatch.setattr(utils, "copy", copy)
    hydras = _run(copy.deepcopy(composed), chdir, fail)
    assert set(hydras["files"]) == {"config.yaml", "hydra.yaml", "overrides.yaml"}
    assert hydras["seen"]["env"] == "set" and not hydras["seen"]["hydra"]
    assert hydras["status"] == ("FAILED" if fail else "COMPLETED")
    assert (hydras["seen"]["cwd"] == hydras["seen"]["output_dir"]) is chdir
    assert ours == hydras


def _same_copy(ours: Any, theirs: Any, source: Any, parents: tuple[Any, Any]) -> int:
    """Assert `ours` and `theirs` (copy.deepcopy) are the same copy of `source`, node by
    node; the number of nodes compared."""
    assert type(ours) is type(theirs) is type(source) and ours is not source
    assert set(ours.__dict__) == set(theirs.__dict__) == set(source.__dict__)
    count = 1
    for key, value in ours.__dict__.items():
        other, original = theirs.__dict__[key], source.__dict__[key]
        if key == "_parent":
            assert value is parents[0] and other is parents[1]
        elif key == "_metadata":
            assert type(value) is type(other) and value.__dict__ == other.__dict__
            assert value is not original and value.flags is not original.flags
            assert value.resolver_cache is not original.resolver_cache
        elif key == "_val":
            assert value is other is original  # values are shared, as OmegaConf copies them
        elif key == "_content" and isinstance(value, (dict, list)):
            assert type(value) is type(other) and len(value) == len(other)
            children: list[list[Any]] = [list(d.values()) if isinstance(d, dict) else list(d)
                                         for d in (value, other, original)]
            if isinstance(value, dict):
                assert list(value) == list(other) == list(original)
            pairs = zip(*children, strict=True)
            for mine, theirs_child, child in pairs:
                count += _same_copy(mine, theirs_child, child, (ours, theirs))
        else:
            assert value == other
    return count


def test_deep_copy_is_copy_deepcopy(composed: Any) -> None:
    from omegaconf import open_dict

    from robodiag.node_copy import deep_copy

    source = copy.deepcopy(composed)
    hydra_node = OmegaConf.masked_copy(source, "hydra")
    hydra_node.hydra._set_parent(source)  # as Hydra's global config holds it
    for node in (source, hydra_node, source.robot):
        parent = node._get_parent()
        assert _same_copy(deep_copy(node), copy.deepcopy(node), node, (parent, parent)) > 50
    copied = deep_copy(source)
    with open_dict(copied):
        copied.robot.name = "changed"
        copied.extra = {"a": [1, 2]}
    OmegaConf.set_readonly(copied.robot, True)
    assert source.robot.name != "changed" and "extra" not in source
    assert not OmegaConf.is_readonly(source.robot)
    assert OmegaConf.to_yaml(deep_copy(source)) == OmegaConf.to_yaml(source)
