"""Bad input through the runner (as the CLI runs it): one clear DataError, the run FAILED.

A test-only acquire stage feeds spc.baseline / spc.detect a normal reference and recordings
with one defect each (other length, other channels, other robot, NaN/inf). Defect names
avoid `nan` and `inf`, which Hydra parses as floats.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import robodiag_spc.plugin  # noqa: F401

import robodiag
from robodiag.errors import DataError
from robodiag.registry import stage
from robodiag.testing import synthetic_recording as make_recording

ROBOT_YAML = """# @package _global_
defaults:
  - override /pipeline: spc_defects
  - _self_
robot:
  name: delta_drv90l
ext:
  spc_test:
    defect: none
"""
PIPELINE_YAML = """name: spc_defects
stages:
  acquire: spc_test.acquire_defect
  baseline: spc.baseline
  detect: spc.detect
"""


@stage("spc_test.acquire_defect", makes={"reference": "recording", "recordings": "recording"},
       config=("ext",))
def acquire_defect(inputs: dict, cfg, ctx) -> dict:
    """Test only: normal reference and two recorded cycles with the configured defect."""
    ref = make_recording(4, seed=1)
    defect = cfg.ext.spc_test.defect
    if defect == "other_length":
        rec = make_recording(2, seed=2, n_samples=2000)
    elif defect == "other_channels":
        rec = make_recording(2, seed=2)
        rec = rec.select_channels([n for n in rec.channel_names if n != "tau_fb_3"])
    elif defect == "other_robot":
        rec = make_recording(2, seed=2, robot="beagle2")
    elif defect in ("nan_value", "inf_value"):
        rec = make_recording(2, seed=2)
        data = rec.data.copy()
        data[1, 7, rec.index("q_cmd_4")] = np.nan if defect == "nan_value" else np.inf
        rec = replace(rec, data=data)
    else:
        rec = make_recording(2, "friction", seed=2)
    return {"reference": ref, "recordings": rec}


@pytest.fixture()
def conf_dir(tmp_path: Path) -> str:
    (tmp_path / "conf" / "robot").mkdir(parents=True)
    (tmp_path / "conf" / "pipeline").mkdir()
    (tmp_path / "conf" / "robot" / "spc_defects.yaml").write_text(ROBOT_YAML)
    (tmp_path / "conf" / "pipeline" / "spc_defects.yaml").write_text(PIPELINE_YAML)
    return str(tmp_path / "conf")


@pytest.mark.parametrize(
    ("defect", "message"),
    [
        ("other_length", "has 2000 samples per cycle, the spc baseline 2411"),
        ("other_channels", "lacks channel\\(s\\) tau_fb_3 that the spc baseline was learned on"),
        ("other_robot", "learned on robot 'delta_drv90l', but .* is 'beagle2'"),
        ("nan_value", "channel 'q_cmd_4' has 1 NaN/inf values \\(first at cycle 1, sample 7\\)"),
        ("inf_value", "channel 'q_cmd_4' has 1 NaN/inf values"),
    ],
)
def test_bad_recordings_fail_with_one_clear_line(conf_dir, tracking_args, run_dir_args, store_dir,
                                                 tmp_path, defect, message) -> None:
    args = ["--config-dir", conf_dir, "+robot=spc_defects", "+stage=detect", "force=true",
            f"ext.spc_test.defect={defect}", *tracking_args, *run_dir_args]
    with pytest.raises(DataError, match=message) as err:
        robodiag.run(args)
    assert "\n" not in str(err.value) and err.value.exit_code == 2
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["status"] == "failed" and "fault_detected" not in summary
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{store_dir / 'mlflow.db'}")
    assert client.get_run(summary["run_ids"]["parent"]).info.status == "FAILED"
    assert not (tmp_path / "run" / "stages" / "detect").exists()


def test_good_recordings_run_through(conf_dir, tracking_args, run_dir_args) -> None:
    summary = robodiag.run(["--config-dir", conf_dir, "+robot=spc_defects", "+stage=detect",
                            "force=true", *tracking_args, *run_dir_args])
    assert summary["status"] == "finished" and summary["fault_detected"] is True
    assert summary["most_responsible_joint"] == 5
