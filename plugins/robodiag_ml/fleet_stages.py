"""Stages that diagnose across units: ``ml.fleet_train``, ``ml.fleet_evaluate``,
``ml.registered_model`` and ``ml.fleet_diagnose``.

They read ``fleet_operations`` (diagnostic operations of many units, labels ``unit``,
``joint``, ``kind``, ``role``, ``severity_factor``) and ``diagnostic_current`` (the current
robot's commissioning and current operations). Features come from the ``features`` component
(``sweep_features``: relative to each unit's own commissioning operations, or absolute); the
model is the ``classifier`` calibrated on held-out units, with a novelty score
(`robodiag_ml.unit_model`). Evaluation holds out whole units (``evaluate.group_folds``).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from typing import Any

import numpy as np

from robodiag.context import StageContext
from robodiag.errors import ConfigError, DataError
from robodiag.models import dumps_tag
from robodiag.recording import Recording
from robodiag.registry import stage
from robodiag_ml.metrics import confusion, macro_f1, matrix_csv, matrix_text
from robodiag_ml.settings import diagnose_settings, evaluate_settings, train_settings
from robodiag_ml.stages import (
    TAG_CLASSIFIER,
    TAG_FEATURES,
    TAG_ROBOT,
    TAG_STATE,
    _classifier,
    _features,
    _frame,
    _plain,
    _requirements,
    _robot_name,
    check_model_fits,
)
from robodiag_ml.unit_model import expected_calibration_error, fit_unit_model, predict

TAG_REFERENCE = "robodiag.features_reference"
TAG_NOVELTY = "robodiag.novelty"
TAG_KIND_JOINTS = "robodiag.kind_joints"
TAG_ECE = "robodiag.heldout_ece"
TAG_UNITS = "robodiag.units"
BANDS = (0.25, 0.5, 1.0, 2.0)  # severity bands, factors of each kind's default severity
UNKNOWN = "unknown"


# ------------------------------------------------------------------------------- checks
def _fleet_units(cfg: Any) -> int | None:
    fleet = cfg.get("fleet")
    units = fleet.get("units") if fleet is not None else None
    return int(units) if isinstance(units, int) and not isinstance(units, bool) else None


def check_calibration_units(units: int, settings: Any, where: str) -> None:
    """ConfigError when the calibration would see too few held-out units."""
    need = max(settings.min_calibration_units, 2 * settings.calibration_folds)
    if units < need:
        raise ConfigError(
            f"{where}: {units} units to train on is too few to calibrate on held-out units "
            f"(train.calibration_folds={settings.calibration_folds} groups of >= 2 units and "
            f"train.min_calibration_units={settings.min_calibration_units}: >= {need}); raise "
            "fleet.units or lower train.calibration_folds")


def _check_features(cfg: Any) -> None:
    spec = cfg.get("features")
    if spec is None or spec.get("name") != "sweep_features":
        raise ConfigError(
            "the fleet stages need features=sweep_relative (or sweep_absolute): features of "
            f"the swept joint, got features.name={spec.get('name') if spec else None!r}")
    _features(cfg).validate_config()


def _check_train(cfg: Any) -> None:
    settings = train_settings(cfg.get("train"))
    _check_features(cfg)
    units = _fleet_units(cfg)
    if units is not None:
        check_calibration_units(units, settings, "fleet.units")


def _check_evaluate(cfg: Any) -> None:
    ev = evaluate_settings(cfg.get("evaluate"))
    settings = train_settings(cfg.get("train"))
    _check_features(cfg)
    units = _fleet_units(cfg)
    if units is None:
        return
    if units < 2 * ev.group_folds:
        raise ConfigError(f"evaluate.group_folds={ev.group_folds} needs >= 2 units per "
                          f"held-out group, fleet.units is {units}; raise fleet.units")
    check_calibration_units(units - -(-units // ev.group_folds), settings,
                            f"fleet.units={units} with evaluate.group_folds={ev.group_folds}")


def _check_diagnose(cfg: Any) -> None:
    diagnose_settings(cfg.get("diagnose"))
    _check_features(cfg)


# -------------------------------------------------------------------------------- data
def _rows(rec: Recording, extractor: Any, roles: tuple[str, ...]) -> tuple[Any, dict]:
    """Features (DataFrame) of the operations of `roles`, and their labels."""
    X_all = extractor.transform(rec)
    keep = np.isin(np.asarray(rec.labels["role"]), roles)
    labels = {k: np.asarray(rec.labels[k])[keep] for k in
              ("kind", "joint", "unit", "severity_factor", "role") if k in rec.labels}
    return _frame(X_all[keep], list(extractor.feature_names_)), labels


def _fit(cfg: Any, rec: Recording, settings: Any, seed: int) -> tuple[Any, Any, Any, Any]:
    """(extractor, fitted model, features, labels) on the ``train`` operations of `rec`."""
    extractor = _features(cfg).fit(rec)
    X, lab = _rows(rec, extractor, ("train",))
    units = len(set(lab["unit"].tolist()))
    check_calibration_units(units, settings, "the training operations")
    fitted = fit_unit_model(
        X, list(extractor.signal_names_), lab["kind"].astype(str), lab["joint"].astype(int),
        lab["severity_factor"].astype(float), lab["unit"], _classifier(cfg).pipeline,
        settings.calibration_folds, settings.calibration, settings.novelty_quantile,
        settings.novelty_margin, seed)
    return extractor, fitted, X, lab


def _fleet(inputs: dict) -> Recording:
    rec = inputs["fleet_operations"]
    missing = [k for k in ("unit", "joint", "kind", "role", "severity_factor")
               if k not in rec.labels]
    if missing:
        raise DataError(f"fleet operations lack per-cycle label(s) {', '.join(missing)}; "
                        "make them with sim.acquire_fleet")
    return rec


# ------------------------------------------------------------------------------- train
@stage(
    "ml.fleet_train",
    needs={"fleet_operations": "recording"},
    makes={"ml_model": "ml_model"},
    config=("robot", "features", "classifier", "train", "fleet"),
    check=_check_train,
    fleet_wide=True,
)
def fleet_train(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Fit on every fleet unit: classifier, calibration and novelty threshold from units held
    out of each fit; register the model; the alias moves on the held-out-unit score."""
    settings = train_settings(cfg.get("train"))
    rec = _fleet(inputs)
    extractor, fitted, X, lab = _fit(cfg, rec, settings, settings.seed)
    names = list(extractor.feature_names_)
    robot = _robot_name(cfg)
    registered = settings.model_name or f"robodiag-{robot}"
    features_cfg = _plain(cfg.features)
    classes = [str(c) for c in fitted.estimator.classes_]
    scores = fitted.scores
    value = scores[settings.metric]
    units = sorted({int(u) for u in lab["unit"]})
    bundle = {"registered_name": registered, "alias": settings.alias, "robot": robot,
              "classes": classes, "feature_names": names, "features": features_cfg,
              "classifier": str(cfg.classifier.name), "metric": settings.metric,
              "value": value, "heldout_scores": scores, "units": units}
    spec = {
        "estimator": fitted.estimator,
        "registered_name": registered,
        "input_example": X.iloc[:2].reset_index(drop=True),
        "pip_requirements": _requirements(),
        "metric": settings.metric,
        "value": value,
        "calibration_error": scores["ece"],
        "alias": settings.alias,
        "tags": {
            TAG_ROBOT: robot,
            TAG_FEATURES: dumps_tag(features_cfg),
            TAG_STATE: dumps_tag(extractor.fitted_state()),
            TAG_REFERENCE: str(features_cfg.get("reference", "relative")),
            TAG_CLASSIFIER: str(cfg.classifier.name),
            TAG_NOVELTY: dumps_tag(fitted.novelty),
            TAG_KIND_JOINTS: dumps_tag(fitted.kind_joints),
            TAG_UNITS: dumps_tag([units[0], units[-1], len(units)]),
            "robodiag.classes": dumps_tag(classes),
        },
    }
    text = (
        f"trained {cfg.classifier.name} ({settings.calibration}-calibrated) on "
        f"{len(X)} operations of {len(units)} units (seeds {units[0]}-{units[-1]}), "
        f"{len(names)} features ({features_cfg.get('reference', 'relative')}); held-out-unit "
        f"scores ({settings.calibration_folds} groups of units): accuracy "
        f"{scores['accuracy']:.4f}, macro F1 {scores['macro_f1']:.4f}, ECE {scores['ece']:.4f};"
        f" novelty threshold {fitted.novelty['threshold']:.3g} ({settings.novelty_margin:g} x "
        f"the held-out quantile {settings.novelty_quantile:g}); registering as '{registered}' "
        f"(alias '{settings.alias}' moves on a better held-out {settings.metric}, or an equal one "
        "with no worse ECE)"
    )
    return {"ml_model": bundle, "model": spec,
            "metrics": {f"heldout_{k}": v for k, v in scores.items()},
            "summary": {f"heldout_{settings.metric}": value, "heldout_ece": scores["ece"],
                        "model_name": registered},
            "text": text}


# ---------------------------------------------------------------------------- evaluate
def _band(factor: float) -> str:
    return f"{factor:g}x"


def _rate(mask: np.ndarray) -> float:
    return float(mask.mean()) if mask.size else float("nan")


def _evaluate_reference(cfg: Any, rec: Recording, ev: Any, settings: Any,
                        ctx: StageContext) -> dict[str, Any]:
    """Predictions on every held-out unit (role train and heldout), fold by fold."""
    from robodiag_ml.unit_model import group_splits

    extractor = _features(cfg).fit(rec)
    X, lab = _rows(rec, extractor, ("train", "heldout"))
    kind, unit = lab["kind"].astype(str), lab["unit"]
    factor, joint = lab["severity_factor"].astype(float), lab["joint"].astype(int)
    known = lab["role"] == "train"
    signal = list(extractor.signal_names_)
    splits = group_splits(np.where(known, kind, "~heldout"), factor, unit, ev.group_folds,
                          ev.seed)
    pred = np.empty(len(kind), dtype=object)
    conf = np.zeros(len(kind))
    novel = np.zeros(len(kind), dtype=bool)
    proba_rows: list[np.ndarray] = []
    proba_idx: list[np.ndarray] = []
    classes: list[str] = []
    for tr, te in ctx.progress(splits, len(splits), "held-out unit groups"):
        tr = tr[known[tr]]
        fitted = fit_unit_model(X.iloc[tr], signal, kind[tr], joint[tr], factor[tr], unit[tr],
                                _classifier(cfg).pipeline, settings.calibration_folds,
                                settings.calibration, settings.novelty_quantile,
                                settings.novelty_margin, settings.seed)
        classes, proba, _, unknown = predict(fitted.estimator, fitted.novelty,
                                             fitted.kind_joints, X.iloc[te], signal, joint[te])
        pred[te] = np.asarray(classes)[proba.argmax(axis=1)]
        conf[te] = proba.max(axis=1)
        novel[te] = unknown
        proba_rows.append(proba)
        proba_idx.append(te)
    proba_all = np.zeros((len(kind), len(classes)))
    for rows, p in zip(proba_idx, proba_rows, strict=True):
        proba_all[rows] = p
    return {"kind": kind, "unit": unit, "factor": factor, "joint": joint, "known": known,
            "pred": pred.astype(str), "conf": conf, "novel": novel, "proba": proba_all,
            "classes": classes, "folds": len(splits)}


def _report(r: dict[str, Any]) -> tuple[dict[str, float], list[str], dict[str, Any]]:
    """Scores, text lines and files of one evaluation (`_evaluate_reference`)."""
    known, kind, pred, novel = r["known"], r["kind"], r["pred"], r["novel"]
    answer = np.where(novel, UNKNOWN, pred)
    classes = r["classes"]
    k_true, k_pred, k_ans = kind[known], pred[known], answer[known]
    matrix = confusion(k_true, k_ans, classes + [UNKNOWN])[: len(classes)]
    clf_matrix = confusion(k_true, k_pred, classes)
    correct = k_ans == k_true
    ece = expected_calibration_error(r["proba"][known], k_pred == k_true)
    normal = k_true == "normal"
    scores: dict[str, float] = {
        "accuracy": float(correct.mean()), "classifier_accuracy": float((k_pred == k_true).mean()),
        "macro_f1": macro_f1(clf_matrix), "ece": ece,
        "healthy_called_faulty": _rate(k_ans[normal] != "normal"),
        "known_unknown_rate": _rate(novel[known]),
        "heldout_units": float(len(set(r["unit"].tolist()))), "folds": float(r["folds"]),
        "n_test": float(known.sum()),
    }
    lines = []
    per_class = []
    for c in classes:
        rows = k_true == c
        tp = matrix[classes.index(c), classes.index(c)]
        precision = tp / max(float(matrix[:, classes.index(c)].sum()), 1.0)
        recall = tp / max(float(rows.sum()), 1.0)
        f1 = 2 * precision * recall / max(precision + recall, 1e-12)
        scores[f"accuracy.{c}"] = float(correct[rows].mean())
        scores[f"f1.{c}"] = float(f1)
        per_class.append(f"{c} {correct[rows].mean():.3f} (F1 {f1:.3f}, n {int(rows.sum())})")
    lines.append("per class, accuracy (unknown counted wrong): " + "; ".join(per_class))
    per_band = []
    factors = r["factor"][known]
    for band in sorted({float(f) for f in factors if f > 0}):
        rows = (factors == band) & ~normal
        f_true, f_ans = k_true[rows], k_ans[rows]
        present = [c for c in classes if c != "normal" and (f_true == c).any()]
        f1s = []
        for c in present:
            tp = float(((f_true == c) & (f_ans == c)).sum())
            prec = tp / max(float((f_ans == c).sum()), 1.0)
            rec_ = tp / max(float((f_true == c).sum()), 1.0)
            f1s.append(2 * prec * rec_ / max(prec + rec_, 1e-12))
        acc = float((f_true == f_ans).mean())
        scores[f"accuracy.band_{_band(band)}"] = acc
        scores[f"macro_f1.band_{_band(band)}"] = float(np.mean(f1s)) if f1s else float("nan")
        band_f1 = scores[f"macro_f1.band_{_band(band)}"]
        per_band.append(f"{_band(band)} {acc:.3f} (macro F1 {band_f1:.3f}, n {int(rows.sum())})")
    lines.append("per severity band (factor of the default severity), faulty operations: "
                 + "; ".join(per_band))
    heldout = ~known
    kinds_out = sorted(set(kind[heldout].tolist()))
    parts = []
    for k in kinds_out:
        rows = heldout & (kind == k)
        rate = _rate(novel[rows])
        scores[f"unknown_rate.{k}"] = rate
        says = {c: int((answer[rows] == c).sum()) for c in [*classes, UNKNOWN]}
        parts.append(f"{k} {rate:.3f} of {int(rows.sum())} ("
                     + ", ".join(f"{c} {n}" for c, n in says.items() if n) + ")")
    if parts:
        lines.append("held-out fault kinds (never trained on), unknown: " + "; ".join(parts))
    files = {"confusion.csv": matrix_csv(classes, clf_matrix),
             "answers.csv": "unit,joint,kind,severity_factor,prediction,confidence,unknown\n"
             + "".join(f"{u},{j},{k},{f:g},{p},{c:.4f},{int(n)}\n" for u, j, k, f, p, c, n in zip(
                 r["unit"], r["joint"], kind, r["factor"], pred, r["conf"], novel,
                 strict=True))}
    lines.insert(0, matrix_text("held-out units, classifier (rows true, columns predicted)",
                                classes, clf_matrix))
    return scores, lines, files


@stage(
    "ml.fleet_evaluate",
    needs={"fleet_operations": "recording"},
    makes={"fleet_evaluation": "ml_evaluation"},
    config=("features", "classifier", "train", "evaluate", "fleet"),
    check=_check_evaluate,
    fleet_wide=True,
)
def fleet_evaluate(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Held-out-unit scores: groups of units never seen in training, per class and severity
    band, calibration (ECE), healthy called faulty, unknown on held-out fault kinds."""
    ev = evaluate_settings(cfg.get("evaluate"))
    settings = train_settings(cfg.get("train"))
    rec = _fleet(inputs)
    result = _evaluate_reference(cfg, rec, ev, settings, ctx)
    scores, lines, files = _report(result)
    reference = str(cfg.features.get("reference", "relative"))
    head = (f"{cfg.classifier.name} on {reference} features, {int(scores['heldout_units'])} "
            f"units held out in {ev.group_folds} groups (GroupKFold on the unit, stratified by "
            f"class and severity; each unit's operations tested by a model that never saw that "
            f"unit): accuracy {scores['accuracy']:.4f} (unknown counted wrong; classifier alone "
            f"{scores['classifier_accuracy']:.4f}), macro F1 {scores['macro_f1']:.4f}, ECE "
            f"{scores['ece']:.4f}, healthy called faulty {scores['healthy_called_faulty']:.4f}, "
            f"known classes unknown {scores['known_unknown_rate']:.4f} over "
            f"{int(scores['n_test'])} operations")
    summary: dict[str, Any] = {k: scores[k] for k in (
        "accuracy", "macro_f1", "ece", "healthy_called_faulty", "known_unknown_rate")}
    summary.update({"heldout_units": int(scores["heldout_units"]),
                    "evaluated_operations": int(scores["n_test"]),
                    "folds": int(scores["folds"]), "features_reference": reference})
    summary.update({k: v for k, v in scores.items() if k.startswith(("accuracy.band_",
                                                                     "unknown_rate."))})
    files["evaluation.json"] = {"scores": scores, "classes": result["classes"],
                                "features_reference": reference}
    bundle = {"classes": result["classes"], "accuracy": scores["accuracy"],
              "macro_f1": scores["macro_f1"], "scores": scores}
    return {"fleet_evaluation": bundle, "metrics": scores, "summary": summary, "files": files,
            "text": "\n".join([head, *lines])}


# --------------------------------------------------------------------- registered model
def _model_ref(settings: Any) -> str:
    return (f"version {settings.model_version}" if settings.model_version is not None
            else f"alias '{settings.model_alias}'")


@stage(
    "ml.registered_model",
    makes={"registered_model": "registered_model"},
    config=("robot", "features", "train", "diagnose"),
    cache=False,
    check=_check_diagnose,
)
def registered_model(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """The registered model diagnose uses (the robot type's champion unless
    diagnose.model_version says otherwise), checked against robot and features; never trains."""
    settings = diagnose_settings(cfg.get("diagnose"))
    train = train_settings(cfg.get("train"))
    robot = _robot_name(cfg)
    name = train.model_name or f"robodiag-{robot}"
    try:
        _, info = ctx.load_model(name, alias=None if settings.model_version else
                                 settings.model_alias, version=settings.model_version)
    except ConfigError as exc:
        message = (f"{exc}; diagnose never trains: train the model first with "
                   f"python -m robodiag +robot={robot} +stage=train")
        if not settings.alarm:
            raise ConfigError(message) from None
        # a detection follow-up: the detection stands; the diagnosis says how to get one
        return {"registered_model": {"registered_name": name, "missing": message},
                "summary": {"model_name": name, "model_missing": True}, "text": message}
    tags = info["tags"]
    where = f"model '{name}' version {info['model_version']}"
    trained_ref = tags.get(TAG_REFERENCE)
    asked_ref = str(cfg.features.get("reference", "relative"))
    if trained_ref is None:
        raise ConfigError(f"{where} is not a fleet model (no features reference); train one "
                          f"with python -m robodiag +robot={robot} +stage=train")
    if trained_ref != asked_ref:
        raise ConfigError(f"{where} was trained on {trained_ref} features, this run diagnoses "
                          f"with {asked_ref} ones (features.reference={asked_ref}); use "
                          f"features.reference={trained_ref} or train a model on {asked_ref} "
                          "features (+stage=train)")
    check_model_fits(info, robot, _plain(cfg.features))
    bundle = {"registered_name": name, "model_version": int(info["model_version"]),
              "model_alias": None if settings.model_version else settings.model_alias,
              "classifier": tags.get(TAG_CLASSIFIER, "")}
    return {"registered_model": bundle,
            "summary": {"model_name": name, "model_version": bundle["model_version"]},
            "text": f"diagnosis model: '{name}' {_model_ref(settings)} -> version "
                    f"{bundle['model_version']} ({bundle['classifier']}, {trained_ref} "
                    "features)"}


# ---------------------------------------------------------------------------- diagnose
def _answer(kind: str, joint: int) -> str:
    return kind if kind in ("normal", UNKNOWN) else f"{kind}_j{joint}"


def _trained_joints_only(rec: Recording, trained: list[int], alarm: bool
                         ) -> tuple[Recording | None, list[int]]:
    """The operations of the joints the model was trained on, and the joints left out.

    After an alarm the detection stands whatever the model knows: a joint the model never saw
    is answered unknown. Asked directly (no alarm), such a joint is the caller's mistake and
    the extractor refuses it in one line."""
    joints = np.asarray(rec.labels.get("joint", []), dtype=int)
    untrained = sorted(set(joints.tolist()) - set(trained))
    if not alarm or not untrained:
        return rec, []
    keep = np.isin(joints, trained)
    return (rec.select_cycles(np.flatnonzero(keep)) if keep.any() else None), untrained


def _untrained_joint(joint: int, trained: list[int], novelty_model: dict | None) -> dict:
    why = (f"the model was not trained on joint {joint} (trained on "
           f"{', '.join(map(str, trained))}; fleet.joints)")
    return {"diagnosis": UNKNOWN, "fault": "unknown", "classifier": None, "confidence": None,
            "probabilities": {}, "novelty": None,
            "novelty_threshold": None if novelty_model is None else
            float(novelty_model["threshold"]), "operations": 0, "unknown_because": why}


def _untrained_answer(joints: list[int], trained: list[int], name: str, version: int,
                      ref: Mapping[str, Any]) -> dict:
    """The follow-up's answer when every alarmed joint is one the model never saw."""
    per_joint = {str(j): _untrained_joint(j, trained, None) for j in joints}
    lead = str(joints[0])
    headline = f"unknown fault on joint {lead}"
    summary: dict[str, Any] = {
               "diagnosis": UNKNOWN, "diagnosis_joint": int(lead), "diagnosis_text": headline,
               "fault": "unknown", "diagnosis_confidence": None, "diagnosis_joints": per_joint,
               "model_name": name, "model_version": version,
               "model_alias": ref.get("model_alias"), "model_classifier": ref.get("classifier")}
    lines = [f"diagnosis: {headline} (model '{name}' version {version})"]
    lines += [f"  joint {j}: unknown: {d['unknown_because']}" for j, d in per_joint.items()]
    bundle: dict[str, Any] = {
              "diagnosis": UNKNOWN, "confidence": None, "classes": [], "joints": per_joint,
              "model_version": version}
    metrics = {"model_version": float(version), "unknown": 1.0}
    return {"diagnosis": bundle, "metrics": metrics, "summary": summary,
            "files": {"diagnosis.json": summary}, "text": "\n".join(lines)}


@stage(
    "ml.fleet_diagnose",
    needs={"registered_model": "registered_model", "diagnostic_current": "recording"},
    makes={"diagnosis": "diagnosis"},
    config=("robot", "features", "diagnose"),
    cache=False,
    check=_check_diagnose,
)
def fleet_diagnose(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Diagnose the current robot's operations of each joint, relative to its own
    commissioning operations: a calibrated class, or unknown (novel, or normal after an
    alarm)."""
    settings = diagnose_settings(cfg.get("diagnose"))
    ref: Mapping[str, Any] = inputs["registered_model"]
    if ref.get("missing"):
        summary: dict[str, Any] = {
            "diagnosis": None, "diagnosis_text": f"not diagnosed: {ref['missing']}",
            "model_name": str(ref["registered_name"]), "model_version": None}
        return {"diagnosis": {"diagnosis": None}, "summary": summary,
                "files": {"diagnosis.json": summary}, "text": summary["diagnosis_text"]}
    name, version = str(ref["registered_name"]), int(ref["model_version"])
    estimator, info = ctx.load_model(name, version=version)
    tags = info["tags"]
    extractor = _features(cfg).with_state(json.loads(tags[TAG_STATE]))
    novelty_model = json.loads(tags[TAG_NOVELTY])
    kind_joints = {k: [int(j) for j in v] for k, v in json.loads(tags[TAG_KIND_JOINTS]).items()}
    known, untrained = _trained_joints_only(inputs["diagnostic_current"], extractor.joints_,
                                            settings.alarm)
    if known is None:
        return _untrained_answer(untrained, extractor.joints_, name, version, ref)
    X, lab = _rows(known, extractor, ("current",))
    trained_on = [str(n) for n in getattr(estimator, "feature_names_in_", X.columns)]
    if trained_on != list(X.columns):
        raise DataError(f"model '{name}' version {version} expects features {trained_on}, the "
                        f"extractor gives {list(X.columns)}")
    joint = lab["joint"].astype(int)
    classes, proba, score, unknown = predict(estimator, novelty_model, kind_joints, X,
                                             list(extractor.signal_names_), joint)
    per_joint: dict[str, Any] = {}
    for j in sorted(set(joint.tolist())):
        rows = joint == j
        p = proba[rows].mean(axis=0)
        kind = classes[int(p.argmax())]
        novel = bool(unknown[rows].mean() > 0.5)
        why = None
        if novel:
            why = "outside what the model knows (novelty)"
        elif kind == "normal" and settings.alarm:
            why = "the classifier says normal, but detection alarmed"
        answer = UNKNOWN if why else kind
        per_joint[str(j)] = {
            "diagnosis": _answer(answer, j), "fault": "unknown" if why else (
                "none" if kind == "normal" else kind),
            "classifier": _answer(kind, j), "confidence": float(p.max()),
            "probabilities": {c: round(float(v), 4) for c, v in zip(classes, p, strict=True)},
            "novelty": float(np.median(score[rows])),
            "novelty_threshold": float(novelty_model["threshold"]),
            "operations": int(rows.sum()), "unknown_because": why}
    for j in untrained:
        per_joint[str(j)] = _untrained_joint(j, extractor.joints_, novelty_model)
    faulty = [j for j, d in per_joint.items() if d["fault"] != "none"]
    lead = faulty[0] if faulty else next(iter(per_joint))
    top = per_joint[lead]
    headline = (f"unknown fault on joint {lead}" if top["fault"] == "unknown"
                else top["diagnosis"])
    summary = {
        "diagnosis": top["diagnosis"] if top["fault"] != "unknown" else UNKNOWN,
        "diagnosis_joint": int(lead),
        "diagnosis_text": headline,
        "fault": top["fault"],
        # a calibrated probability of the class named; none for unknown (see per joint)
        "diagnosis_confidence": None if top["fault"] == "unknown" else top["confidence"],
        "diagnosis_joints": per_joint,
        "model_name": name,
        "model_version": version,
        "model_alias": ref.get("model_alias"),
        "model_classifier": ref.get("classifier"),
    }
    lines = [f"diagnosis: {headline} (model '{name}' version {version}"
             + (f", alias {ref['model_alias']}" if ref.get("model_alias") else "") + ")"]
    for j, d in per_joint.items():
        if d["classifier"] is None:
            lines.append(f"  joint {j}: unknown: {d['unknown_because']}")
            continue
        lines.append(
            f"  joint {j}: {d['diagnosis']}; classifier {d['classifier']} p={d['confidence']:.3f}"
            f"; novelty {d['novelty']:.3g} (threshold {d['novelty_threshold']:.3g})"
            + (f"; unknown: {d['unknown_because']}" if d["unknown_because"] else "")
            + f"; {d['operations']} operations")
    bundle = {"diagnosis": summary["diagnosis"], "confidence": top["confidence"],
              "classes": classes, "joints": per_joint, "model_version": version}
    metrics = {"model_version": float(version), "classifier_confidence": top["confidence"],
               "unknown": float(top["fault"] == "unknown")}
    return {"diagnosis": bundle, "metrics": metrics,
            "summary": summary, "files": {"diagnosis.json": summary}, "text": "\n".join(lines)}
