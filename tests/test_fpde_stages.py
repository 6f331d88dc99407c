"""FPDE stages called directly: bounds -> detect -> report, evaluate, artifact round trip."""

from __future__ import annotations

import functools

import numpy as np
import pytest
from fpde_synth import recording
from omegaconf import OmegaConf

from robodiag import artifacts
from robodiag.context import StageContext
from robodiag.errors import ConfigError, DataError
from robodiag.registry import get_stage
from robodiag.testing import compose


@functools.lru_cache(maxsize=2)
def _composed(bounds):
    return compose(["+robot=beagle2", f"bounds={bounds}"])


def config(bounds="kinematic", isolation="kinematic", **fpde):
    """FPDE config from conf/; the synthetic recordings are kinematic (no physics): their joints
    are named by the bounds, not by the dynamic residual."""
    cfg = _composed(bounds)
    node = OmegaConf.create(OmegaConf.to_container(  # plain: fpde_settings checks it alone
        cfg, resolve=True))
    node = OmegaConf.masked_copy(node, ["robot", "bounds", "filter", "reaction", "fpde"])
    node.fpde.isolation = isolation
    for key, value in fpde.items():
        node.fpde[key] = value
    return node


def run(name, inputs, cfg, tmp_path):
    sd = get_stage(name)
    ctx = StageContext(stage=name.split(".")[1], plugin=name, run_dir=tmp_path, quiet=True)
    sub = OmegaConf.masked_copy(cfg, [k for k in sd.config if k in cfg])
    out = sd.fn(inputs, sub, ctx)
    for artifact, type_name in sd.makes.items():
        artifacts.check_type(artifact, type_name, out[artifact], name)
    return out


CASE = [
    {"kind": "joint", "joint": 1, "t": [0.0, 0.5], "size": 0.1},
    {"kind": "joint", "joint": 2, "t": [0.0, 0.5], "size": 0.1},
    {"kind": "joint", "joint": 1, "t": [2.75, 3.0], "size": 0.12},
    {"kind": "link", "link": 3, "t0": 4.5, "scale": 1.3},
]


@pytest.fixture(scope="module")
def bounds(tmp_path_factory):
    out = run("fpde.bounds", {"reference": recording([[]])}, config(), tmp_path_factory.mktemp("b"))
    return out["fpde_bounds"]


def test_bounds_stage_makes_the_baseline_bundle(bounds):
    assert bounds["kind"] == "kinematic" and bounds["robot"] == "beagle2"
    assert bounds["lower"].shape == (5000, 10) and np.all(bounds["lower"] <= bounds["upper"])


def test_detect_and_report_stages_on_the_case_study(bounds, tmp_path):
    cfg = config()
    det_out = run("fpde.detect", {"recordings": recording([CASE]), "fpde_bounds": bounds}, cfg,
                  tmp_path)
    summary = det_out["summary"]
    assert summary["fault_detected"] is True
    assert summary["faulty_intervals"][:2] == [1, 2] and 19 in summary["faulty_intervals"]
    assert {"J1", "J2", "L3"} <= set(summary["components"])
    assert summary["reaction"] == "emergency_stop"
    # the detection survives the runner's artifact store; the report runs on the loaded copy
    path = artifacts.save(det_out["fpde_detection"], "fpde_detection", tmp_path, "det")
    loaded = artifacts.load(path, "fpde_detection")
    rep = run("fpde.report", {"fpde_detection": loaded}, cfg, tmp_path)
    text = rep["text"]
    header = "interval time (s) CIx CVx CIy CVy CIxv CVxv CIyv CVyv Jx Jy Jxv Jyv  fault"
    assert " ".join(header.split()) in " ".join(text.split())
    rows = {r["interval"]: r for r in rep["fpde_report"]["rows"]}
    assert "J1" in rows["12"]["fault"] and rows["19"]["fault"] == "L3"
    assert rows["8"]["fault"] == "#" and rows["8"]["CIx"] == "#"
    assert "reaction: emergency_stop (interval 1" in text
    files = rep["files"]
    assert files["fpde_report.csv"].splitlines()[0].startswith("cycle,interval,CIx,CVx")
    csv_head = files["fpde_report.csv"].splitlines()[0]
    assert csv_head.endswith(",start_s,end_s,CIx_s,CIy_s,CIxv_s,CIyv_s")
    assert rows["12"]["start_s"] == "2.750" and rows["12"]["end_s"] == "3.000"
    assert "Legend" in text and "M<v> a modelling" in text
    assert len(files["fpde_report.csv"].splitlines()) == 21
    assert files["fpde_report.json"]["cycles"][0]["faulty_intervals"][0]["interval"] == 1
    for name in ("fpde_end_effector.png", "fpde_joints.png", "fpde_joint_speeds.png"):
        assert type(files[name]).__name__ == "Figure"
    artifacts.write_file(tmp_path, "fpde_end_effector.png", files["fpde_end_effector.png"])
    assert (tmp_path / "fpde_end_effector.png").read_bytes()[:4] == b"\x89PNG"


def test_healthy_recording_judges_no_fault(bounds, tmp_path):
    out = run("fpde.detect", {"recordings": recording([[]]), "fpde_bounds": bounds}, config(),
              tmp_path)
    assert out["summary"]["fault_detected"] is False and out["summary"]["faulty_intervals"] == []
    assert out["summary"]["reaction"] == "none"


def test_evaluate_stage_scores_against_truth(bounds, tmp_path):
    joint = {"kind": "joint", "joint": 2, "t": [1.0, 1.5], "size": 0.15}
    link = {"kind": "link", "link": 1, "t0": 3.0, "scale": 1.1}
    bias = {"kind": "bias", "joint": 3, "t0": 2.0, "size": 0.05}
    scenarios = recording([[], [], [joint], [link], [bias], [joint, link]])
    out = run("fpde.evaluate", {"scenarios": scenarios, "fpde_bounds": bounds}, config(),
              tmp_path)
    m = out["metrics"]
    assert m["false_alarm_intervals"] == 0 and m["false_alarm_runs"] == 0
    assert m["isolation_accuracy"] >= 0.9 and m["detection_precision"] >= 0.9
    assert out["summary"]["accuracy"] == m["isolation_accuracy"]
    assert out["fpde_evaluation"]["healthy_runs"] == 2
    assert "isolation accuracy" in out["text"]


def test_stage_config_and_data_errors(bounds, tmp_path):
    with pytest.raises(ConfigError, match="unknown key 'fpde.axis'"):
        run("fpde.detect", {"recordings": recording([[]]), "fpde_bounds": bounds},
            config(axis=["x"]), tmp_path)
    with pytest.raises(DataError, match="axes \\['x', 'y'\\], fpde.axes is \\['x'\\]"):
        run("fpde.detect", {"recordings": recording([[]]), "fpde_bounds": bounds},
            config(axes=["x"]), tmp_path)
    cfg = config()
    cfg.reaction.joint = "explode"
    with pytest.raises(ConfigError, match="reaction.joint: unknown action 'explode'"):
        run("fpde.detect", {"recordings": recording([[]]), "fpde_bounds": bounds}, cfg, tmp_path)
    ref = recording([[]])
    ref = ref.select_channels([n for n in ref.channel_names if n != "qd_cmd_2"])
    with pytest.raises(DataError, match="commanded trajectory channel\\(s\\) qd_cmd_2"):
        run("fpde.bounds", {"reference": ref}, config(), tmp_path)
    no_truth = recording([[]])
    no_truth.truth = None
    with pytest.raises(DataError, match="no ground truth"):
        run("fpde.evaluate", {"scenarios": no_truth, "fpde_bounds": bounds}, config(), tmp_path)


@pytest.mark.parametrize(("key", "value", "message"), [
    ("ee_source", "camera", "fpde.ee_source: 'camera' is not one of auto, measured, model"),
    ("isolation", "fuzzy", "fpde.isolation: 'fuzzy' is not one of dynamic, kinematic"),
    ("gripper_windows", 1.0, "fpde.gripper_windows: expected list"),
    ("residual_window", 0, "fpde.residual_window must be an int >= 1, got 0"),
    ("residual_margin", 0.0, "fpde.residual_margin must be > 0, got 0.0"),
    ("report_cycle", -1, "fpde.report_cycle must be an int >= 0, got -1"),
    ("axes", ["x", "x"], "fpde.axes: \\['x', 'x'\\] is not a list of distinct axes"),
])
def test_fpde_settings_reject_bad_values(key, value, message):
    from robodiag_fpde.settings import fpde_settings

    assert fpde_settings(config()).residual_window == 25
    with pytest.raises(ConfigError, match=message):
        fpde_settings(config(**{key: value}))
