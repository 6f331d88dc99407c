"""Fleet diagnosis: unit-relative features, calibration and novelty on held-out units, the
model refusals, and (slow) train -> detect follow-up -> diagnose on a small fleet."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from robodiag_ml.sweep_features import SweepFeatures
from robodiag_ml.unit_model import expected_calibration_error, fit_unit_model, predict

import robodiag
from robodiag.context import StageContext
from robodiag.errors import ConfigError
from robodiag.recording import ChannelSpec, Recording, make_labels

SMALL = ["+robot=delta_drv90l", "fleet=small", "acquire.diagnostic.current=2",
         "train.model_name=ml-test-fleet"]


def _sweeps(units: list[int], gain: list[float], roles: list[str], rng) -> Recording:
    """Sweep operations of joint 1: unit u's torque is gain[u] x a common profile."""
    n, t = len(units), np.arange(200) * 0.006
    qd = np.where(t < 0.6, 1.0, -1.0)[None, :].repeat(n, 0)
    q = np.cumsum(qd, axis=1) * 0.006
    tau = (np.asarray(gain)[:, None] * (0.5 + 0.3 * np.sign(qd) + 0.05 * np.sin(40 * t))
           + 0.01 * rng.standard_normal((n, 200)))
    q_fb = q - 1e-3 * np.sign(qd) * np.asarray(gain)[:, None]
    acc = np.asarray(gain)[:, None] * np.sin(2 * np.pi * 30 * t) + 0.01 * rng.standard_normal(
        (n, 200))
    data = np.stack([q, qd, q_fb, qd, tau, acc], axis=-1)
    names = [("q_cmd_1", "q_cmd"), ("qd_cmd_1", "qd_cmd"), ("q_fb_1", "q_fb"),
             ("qd_fb_1", "qd_fb"), ("tau_fb_1", "tau_fb"), ("acc_z", "acc")]
    specs = tuple(ChannelSpec(a, k, 1 if a != "acc_z" else None, "") for a, k in names)
    labels = make_labels(n)
    labels.update({"unit": np.asarray(units), "joint": np.ones(n, dtype=int),
                   "role": np.asarray(roles)})
    return Recording(data, specs, 0.006, labels, meta={"source": "test"}).validate()


def test_relative_features_take_out_the_unit_absolute_ones_keep_it() -> None:
    rng = np.random.default_rng(0)
    rec = _sweeps([1, 1, 1, 2, 2, 2], [1.0] * 3 + [1.6] * 3,
                  ["reference", "reference", "train"] * 2, rng)
    rel = SweepFeatures(reference="relative").fit(rec)
    absolute = SweepFeatures(reference="absolute").fit(rec)
    r, a = rel.signals(rec), absolute.signals(rec)
    names = rel.signal_names_
    for name in ("tau.odd", "tau.std", "qerr.odd", "acc.std"):
        k = names.index(name)
        assert abs(r[2, k] - r[5, k]) < 0.1  # healthy ops of two units: same relative value
        assert abs(a[5, k] / a[2, k] - 1.6) < 0.1  # absolute: the units differ by their gain
    assert rel.feature_names_[-1] == "joint_1" and rel.transform(rec)[:, -1].tolist() == [1] * 6
    with pytest.raises(Exception, match="unit 2 has no commissioning"):
        rel.signals(rec.select_cycles([0, 1, 2, 5]))


def _features_of_units(n_units: int, rng, shift: float = 0.0):
    """Relative-feature rows of `n_units` units: normal and two fault kinds at 2 severities."""
    import pandas as pd

    rows, kind, factor, unit = [], [], [], []
    signature = {"normal": np.zeros(4), "friction": np.array([3.0, 0.5, 0.0, 0.0]),
                 "belt": np.array([0.0, -0.5, 2.0, 1.0])}
    for u in range(n_units):
        gain = 1 + 0.15 * rng.standard_normal()  # the fault's size differs a bit per unit
        for k, sig in signature.items():
            for f in ([0.0] if k == "normal" else [0.5, 2.0]):
                for _ in range(4):
                    rows.append(f * gain * sig + 0.2 * rng.standard_normal(4) + shift)
                    kind.append(k)
                    factor.append(f)
                    unit.append(u)
    X = pd.DataFrame(np.asarray(rows), columns=["a", "b", "c", "d"])
    X["joint_1"] = 1.0
    return X, np.asarray(kind), np.ones(len(kind), dtype=int), np.asarray(factor), np.asarray(unit)


def test_a_follow_up_sets_aside_the_joints_the_model_never_saw() -> None:
    from robodiag_ml.fleet_stages import _trained_joints_only

    rec = _sweeps([0, 0, 1, 1], [1.0, 1.0, 1.1, 1.1], ["current"] * 4,
                  np.random.default_rng(0))
    rec.labels["joint"] = np.asarray([2, 3, 2, 3])
    known, untrained = _trained_joints_only(rec, [2, 5], alarm=True)
    assert untrained == [3] and known is not None
    assert known.n_cycles == 2 and set(known.labels["joint"].tolist()) == {2}
    only3 = rec.select_cycles([1, 3])
    assert _trained_joints_only(only3, [2, 5], alarm=True) == (None, [3])
    # asked directly (no alarm), nothing is set aside: the extractor refuses joint 3
    same, none = _trained_joints_only(rec, [2, 5], alarm=False)
    assert same is rec and none == []


def test_calibrated_on_held_out_units_and_unknown_for_what_it_never_saw() -> None:
    from robodiag import registry

    rng = np.random.default_rng(3)
    X, kind, joint, factor, unit = _features_of_units(16, rng)
    fitted = fit_unit_model(X, ["a", "b", "c", "d"], kind, joint, factor, unit,
                            registry.create("classifier", "logistic").pipeline, 4, "sigmoid",
                            0.99, 2.0, 0)
    assert fitted.scores["accuracy"] > 0.95 and fitted.scores["ece"] < 0.1
    assert fitted.kind_joints == {"belt": [1], "friction": [1], "normal": [1]}
    fresh, fk, fj, _, _ = _features_of_units(6, np.random.default_rng(11))
    classes, proba, _, unknown = predict(fitted.estimator, fitted.novelty, fitted.kind_joints,
                                         fresh, ["a", "b", "c", "d"], fj)
    pred = np.asarray(classes)[proba.argmax(axis=1)]
    assert (pred == fk).mean() > 0.95 and unknown.mean() < 0.05  # new units: known, right
    assert np.allclose(proba.sum(axis=1), 1.0)
    novel = fresh.copy()
    novel[["a", "b", "c", "d"]] = np.array([0.0, 0.0, -3.0, 3.0])  # a kind never trained on
    assert predict(fitted.estimator, fitted.novelty, fitted.kind_joints, novel,
                   ["a", "b", "c", "d"], fj)[3].all()


def test_expected_calibration_error_is_the_gap_between_confidence_and_accuracy() -> None:
    proba = np.array([[0.9, 0.1]] * 10)
    assert expected_calibration_error(proba, np.array([True] * 9 + [False])) == pytest.approx(0)
    assert expected_calibration_error(proba, np.array([True] * 5 + [False] * 5)) == \
        pytest.approx(0.4)


class _Models:
    def __init__(self, tags: dict[str, str]) -> None:
        self.tags = tags

    def load_model(self, name, alias=None, version=None):
        return None, {"model_name": name, "model_version": 4, "tags": self.tags}


def test_a_model_of_absolute_features_is_refused_for_relative_ones_and_the_reverse(
        tmp_path: Path) -> None:
    from robodiag.registry import get_stage
    from robodiag.testing import compose

    fn = get_stage("ml.registered_model").fn
    for trained, asked in (("absolute", "relative"), ("relative", "absolute")):
        cfg = compose(["+robot=delta_drv90l", f"features=sweep_{asked}"])
        ctx = StageContext("model", "ml.registered_model", tmp_path, True,
                           models=_Models({"robodiag.features_reference": trained,
                                           "robodiag.robot": "delta_drv90l"}))
        with pytest.raises(ConfigError, match=f"version 4 was trained on {trained} features, "
                                              f"this run diagnoses with {asked} ones") as err:
            fn({}, cfg, ctx)
        assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("stage", "overrides", "message"),
    [
        ("train", "fleet.severities=[-0.25,1.0]", "fleet.severities must hold numbers > 0"),
        ("evaluate", "+fleet.kinds.short.fault={name:link_deflection,link:2,severity:0.6,"
         "shorten:true} fleet.severities=[2.0]", "is beyond the fault model"),
        ("diagnose", "acquire.diagnostic.joints=[8]", "joint 8 has no diagnostic operation"),
        ("train", "fleet.units=6", "too few to calibrate on held-out units"),
        ("evaluate", "evaluate.group_folds=2", "too few to calibrate on held-out units"),
        ("diagnose", "features=drv90l_joint5", "the fleet stages need features=sweep_relative"),
        ("train", "train.calibration=platt", "train.calibration 'platt' is unknown"),
        ("train", "classifier.n_estimators=abc", "wrong type for 'n_estimators'"),
    ],
)
def test_bad_input_is_one_line_exit_2_before_any_simulation(
        tracking_args, run_dir_args, tmp_path, stage, overrides, message) -> None:
    with pytest.raises(ConfigError, match=message) as err:
        robodiag.run([*SMALL, f"+stage={stage}", *overrides.split(), *tracking_args,
                      *run_dir_args])
    assert "\n" not in str(err.value) and err.value.exit_code == 2
    assert not (tmp_path / "run" / "stages").exists()  # no stage started, nothing simulated


@pytest.mark.slow  # creates an MLflow store
def test_diagnose_never_trains_a_missing_model_is_one_line_saying_how(
        tracking_args, run_dir_args, tmp_path) -> None:
    with pytest.raises(ConfigError, match="no registered model 'ml-test-fleet'.*diagnose never "
                       "trains: train the model first with python -m robodiag "
                       "\\+robot=delta_drv90l \\+stage=train") as err:
        robodiag.run([*SMALL, "+stage=diagnose", *tracking_args, *run_dir_args])
    assert "\n" not in str(err.value) and err.value.exit_code == 2
    assert not (tmp_path / "run" / "stages" / "acquire_current").exists()  # nothing simulated


@pytest.mark.slow  # ~3 min: a 12-unit fleet simulated and trained, then three follow-ups
def test_train_then_detection_follow_ups_diagnose_the_joint_detection_named(
        tracking_args, tmp_path) -> None:
    def run(name: str, *args: str) -> dict:
        return robodiag.run([*SMALL, *args, *tracking_args, f"hydra.run.dir={tmp_path / name}",
                             "quiet=true"])

    trained = run("train", "+stage=train")
    assert trained["model_version"] == 1 and trained["alias_moved"] is True
    assert trained["heldout_accuracy"] > 0.9 and trained["heldout_ece"] < 0.1
    again = run("train2", "+stage=train", "force=true")  # the same score, as calibrated: a tie
    assert again["model_version"] == 2 and again["alias_moved"] is True
    detected = run("detect", "+stage=detect", "acquire.seed=31",
                   "fault.faults=[{name:friction,joint:2,severity:2.0}]")
    assert detected["fault_detected"] and detected["most_responsible_joint"] == 2
    assert detected["follow_up"]["with"] == {"acquire.diagnostic.joints": 2,
                                             "diagnose.alarm": True}
    assert detected["diagnosis_joint"] == 2
    assert detected["diagnosis"] in ("friction_j2", "unknown")  # never normal
    assert detected["model_version"] == 2  # the champion
    # joint 3 is not among the small fleet's joints (2, 5): the detection stands, the
    # follow-up answers unknown and says why, the command does not fail
    outside = run("detect3", "+stage=detect", "acquire.seed=33",
                  "fault.faults=[{name:friction,joint:3,severity:2.0}]")
    assert outside["fault_detected"] and outside["most_responsible_joint"] == 3
    assert outside["diagnosis"] == "unknown" and outside["diagnosis_joint"] == 3
    assert "not trained on joint 3" in outside["diagnosis_joints"]["3"]["unknown_because"]
    for name, fault, expected in (("none", "fault=none", "normal"),
                                  ("half", "fault.faults=[{name:friction,joint:5,severity:1.0}]",
                                   "friction_j5")):
        diagnosed = run(name, "+stage=diagnose", "acquire.seed=32", fault)
        assert diagnosed["diagnosis"] == expected and diagnosed["diagnosis_joint"] == 5
        assert 0.5 < diagnosed["diagnosis_confidence"] <= 1.0
        assert diagnosed["fault"] == ("none" if expected == "normal" else "friction")
    on_disk = json.loads((tmp_path / "half" / "summary.json").read_text())
    assert on_disk["diagnosis_joints"]["5"]["novelty"] < on_disk["diagnosis_joints"]["5"][
        "novelty_threshold"]
    with pytest.raises(ConfigError, match="trained on relative features, this run "
                       "diagnoses with absolute ones"):
        run("abs", "+stage=diagnose", "features=sweep_absolute")
    with pytest.raises(ConfigError, match="model 'ml-test-fleet' has no alias 'nosuch'"):
        run("alias", "+stage=diagnose", "diagnose.model_alias=nosuch")
    assert not (tmp_path / "abs" / "stages" / "acquire_current").exists()  # nothing simulated
