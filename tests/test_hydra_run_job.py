"""A judged config's job runs as Hydra's own ``run_job`` runs it: the same saved configs, the
same config for the task and in Hydra's global state, the same working dir and return."""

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


def _run(which: str, cfg: Any, chdir: bool, fail: bool) -> dict[str, Any]:
    """Run a recording task on `cfg` through Hydra's run_job or robodiag's; what it saw."""
    from hydra._internal.callbacks import Callbacks
    from hydra.core.hydra_config import HydraConfig
    from hydra.core.utils import run_job
    from hydra.types import HydraContext
    from omegaconf import open_dict, read_write

    from robodiag.hydra_runtime import _run_one_job, hydra_session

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
        if which == "hydra":
            ret = run_job(hydra_context=context, task_function=task, config=cfg,
                          job_dir_key="hydra.run.dir", job_subdir_key=None)
        else:
            ret = _run_one_job(context, task, cfg)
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
def test_run_job_is_hydras(composed: Any, chdir: bool, fail: bool) -> None:
    hydras = _run("hydra", copy.deepcopy(composed), chdir, fail)
    ours = _run("robodiag", copy.deepcopy(composed), chdir, fail)
    assert set(hydras["files"]) == {"config.yaml", "hydra.yaml", "overrides.yaml"}
    assert hydras["seen"]["env"] == "set" and not hydras["seen"]["hydra"]
    assert hydras["status"] == ("FAILED" if fail else "COMPLETED")
    assert (hydras["seen"]["cwd"] == hydras["seen"]["output_dir"]) is chdir
    assert ours == hydras
