"""Stages ``ml.train``, ``ml.evaluate`` and ``ml.diagnose`` (paper 001 §3.2, §4.3, Tables 4-6).

All three read labelled operations (a Recording, class in ``labels["condition"]``): the twin's
diagnostic operations or any real data source. Every fitted part (feature-line selection,
scaler, classifier) is fitted on training operations only.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np

from robodiag.context import StageContext
from robodiag.errors import ConfigError, DataError
from robodiag.models import dumps_tag
from robodiag.recording import Recording
from robodiag.registry import create_from_config, stage
from robodiag_ml.classifiers import pair_decisions, votes
from robodiag_ml.data import folds, holdout, labelled
from robodiag_ml.features import resolve_channels, signals
from robodiag_ml.metrics import confusion, macro_f1, matrix_csv, matrix_text, pair_matrices
from robodiag_ml.settings import diagnose_settings, evaluate_settings, train_settings

TAG_ROBOT = "robodiag.robot"
TAG_FEATURES = "robodiag.features"
TAG_STATE = "robodiag.features_state"
TAG_CLASSIFIER = "robodiag.classifier"


def _plain(node: Any) -> Any:
    from omegaconf import DictConfig, OmegaConf

    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node


def _features(cfg: Any) -> Any:
    if cfg.get("features") is None:
        raise ConfigError("no features configured; choose one with features=<name>")
    return create_from_config("features", cfg.features, "'features'")


def _classifier(cfg: Any) -> Any:
    if cfg.get("classifier") is None:
        raise ConfigError("no classifier configured; choose one with classifier=<name>")
    return create_from_config("classifier", cfg.classifier, "'classifier'")


def _frame(values: np.ndarray, names: list[str]) -> Any:
    import pandas as pd

    return pd.DataFrame(values, columns=names)


def _robot_name(cfg: Any) -> str:
    robot = cfg.get("robot")
    return str(robot.get("name")) if robot is not None and robot.get("name") else "robot"


def _requirements() -> list[str]:
    from importlib.metadata import version

    return [f"scikit-learn=={version('scikit-learn')}", f"skops=={version('skops')}",
            f"numpy=={version('numpy')}", f"pandas=={version('pandas')}"]


def _check_train(cfg: Any) -> None:
    train_settings(cfg.get("train"))


def _check_evaluate(cfg: Any) -> None:
    evaluate_settings(cfg.get("evaluate"))


def _check_diagnose(cfg: Any) -> None:
    diagnose_settings(cfg.get("diagnose"))


# ------------------------------------------------------------------------------------- train
@stage(
    "ml.train",
    needs={"operations": "recording"},
    makes={"ml_model": "ml_model"},
    config=("robot", "features", "classifier", "train"),
    check=_check_train,
)
def train(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Fit features + classifier on a seeded stratified split; register the model (MLflow)."""
    settings = train_settings(cfg.get("train"))
    rec, y = labelled(inputs["operations"], settings.classes, "operations", 2)
    tr, te = holdout(y, settings.test_size, settings.seed)
    extractor = _features(cfg).fit(rec.select_cycles(tr), y[tr])
    names = list(extractor.feature_names_)
    X = _frame(extractor.transform(rec), names)
    model = _classifier(cfg).pipeline().fit(X.iloc[tr], y[tr])
    classes = [str(c) for c in model.classes_]
    pred = np.asarray(model.predict(X.iloc[te])).astype(str)
    matrix = confusion(y[te], pred, classes)
    scores = {"accuracy": float(np.trace(matrix) / matrix.sum()), "macro_f1": macro_f1(matrix)}
    value = scores[settings.metric]
    robot = _robot_name(cfg)
    registered = settings.model_name or f"robodiag-{robot}"
    features_cfg = _plain(cfg.features)
    state = extractor.fitted_state()
    bundle = {
        "registered_name": registered,
        "alias": settings.alias,
        "robot": robot,
        "classes": classes,
        "feature_names": names,
        "features": features_cfg,
        "features_state": state,
        "classifier": str(cfg.classifier.name),
        "metric": settings.metric,
        "value": value,
        "n_train": len(tr),
        "n_validation": len(te),
    }
    spec = {
        "estimator": model,
        "registered_name": registered,
        "input_example": X.iloc[tr[:2]].reset_index(drop=True),
        "pip_requirements": _requirements(),
        "metric": settings.metric,
        "value": value,
        "alias": settings.alias,
        "tags": {
            TAG_ROBOT: robot,
            TAG_FEATURES: dumps_tag(features_cfg),
            TAG_STATE: dumps_tag(state),
            TAG_CLASSIFIER: str(cfg.classifier.name),
            "robodiag.classes": dumps_tag(classes),
        },
    }
    text = (
        f"trained {cfg.classifier.name} on {len(tr)} operations ({len(names)} features: "
        f"{', '.join(names)}); validation {settings.metric} {value:.4f} on {len(te)} held-out "
        f"operations; registering as '{registered}' (alias '{settings.alias}' moves if better)"
    )
    return {
        "ml_model": bundle,
        "model": spec,
        "metrics": {f"validation_{k}": v for k, v in scores.items()},
        "summary": {"validation_" + settings.metric: value, "model_name": registered},
        "text": text,
    }


# ---------------------------------------------------------------------------------- evaluate
def _raw(rec: Recording, selectors: list[str]) -> np.ndarray:
    x = signals(rec, resolve_channels(rec, selectors, "evaluate.baseline_channels"))
    return x.reshape(x.shape[0], -1)


def _baseline_model() -> Any:
    from sklearn.pipeline import Pipeline
    from sklearn.preprocessing import StandardScaler
    from sklearn.svm import SVC

    return Pipeline([("scale", StandardScaler()), ("svc", SVC(decision_function_shape="ovo"))])


@stage(
    "ml.evaluate",
    needs={"operations": "recording"},
    makes={"ml_evaluation": "ml_evaluation"},
    config=("features", "classifier", "evaluate"),
    check=_check_evaluate,
)
def evaluate(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Holdout or k-fold scores: accuracy, macro F1, confusion matrices, feature importance."""
    from sklearn.inspection import permutation_importance

    settings = evaluate_settings(cfg.get("evaluate"))
    needed = max(settings.cv_folds, 2)
    rec, y = labelled(inputs["operations"], settings.classes, "operations", needed)
    classes = list(dict.fromkeys(y.tolist()))  # in the order of the data (normal first)
    spec = cfg.features
    base_sel = settings.baseline_channels or list(dict.fromkeys(
        list(spec.get("stats_channels") or []) + list(spec.get("fft_channels") or [])))
    raw = _raw(rec, base_sel) if settings.baseline == "raw" else None
    if settings.baseline == "stats_forest":
        from robodiag_ml.statistics import forest_baseline

        raw, baseline_model, baseline_what = forest_baseline(rec)
    elif raw is not None:
        baseline_model = _baseline_model
        baseline_what = (f"raw {raw.shape[1]} values of {', '.join(base_sel)}, standardised "
                         "+ SVC")
    truth, pred, base_pred = [], [], []
    pair_votes: dict[tuple[str, str], list[np.ndarray]] = {}
    importance: dict[str, list[float]] = {}
    n_folds = 0
    splits = list(folds(y, settings.cv_folds, settings.test_size, settings.seed))
    for k, (tr, te) in enumerate(ctx.progress(splits, len(splits), "evaluation folds")):
        extractor = _features(cfg).fit(rec.select_cycles(tr), y[tr])
        names = list(extractor.feature_names_)
        X = _frame(extractor.transform(rec), names)
        model = _classifier(cfg).pipeline().fit(X.iloc[tr], y[tr])
        truth.append(y[te])
        pred.append(np.asarray(model.predict(X.iloc[te])).astype(str))
        pairs = pair_decisions(model, X.iloc[te])
        if pairs is not None:
            for key, value in pairs.items():
                pair_votes.setdefault(key, []).append(value)
        if settings.importance_repeats:
            result = permutation_importance(model, X.iloc[te], y[te], scoring="accuracy",
                                            n_repeats=settings.importance_repeats,
                                            random_state=settings.seed + k)
            for name, drops in zip(names, result.importances, strict=True):
                importance.setdefault(name, []).extend(drops.tolist())
        if raw is not None:
            base = baseline_model().fit(raw[tr], y[tr])
            base_pred.append(np.asarray(base.predict(raw[te])).astype(str))
        n_folds += 1
    y_true, y_pred = np.concatenate(truth), np.concatenate(pred)
    matrix = confusion(y_true, y_pred, classes)
    votes_all = ({key: np.concatenate(v) for key, v in pair_votes.items()}
                 if pair_votes else None)
    pairs_out = pair_matrices(y_true, y_pred, classes, votes_all)
    accuracy = float(np.trace(matrix) / matrix.sum())
    scores = {"accuracy": accuracy, "macro_f1": macro_f1(matrix), "n_test": float(len(y_true)),
              "folds": float(n_folds)}
    for name, pair in pairs_out.items():
        scores[f"pair_accuracy.{name}"] = float(pair["accuracy"])
    imp_names = list(importance)
    imp_mean = np.array([np.mean(importance[n]) for n in imp_names])
    imp_std = np.array([np.std(importance[n]) for n in imp_names])
    for name, value in zip(imp_names, imp_mean, strict=True):
        scores[f"permutation_importance.{name}"] = float(value)
    summary: dict[str, Any] = {"accuracy": accuracy, "macro_f1": scores["macro_f1"],
                               "evaluated_operations": len(y_true), "folds": n_folds}
    split = (f"{settings.cv_folds}-fold stratified cross-validation" if settings.cv_folds
             else f"stratified holdout {1 - settings.test_size:g}/{settings.test_size:g}")
    lines = [f"{cfg.classifier.name} on {len(y)} operations ({split}, seed {settings.seed}): "
             f"accuracy {accuracy:.4f}, macro F1 {scores['macro_f1']:.4f} over {len(y_true)} "
             "test operations", matrix_text("all classes", classes, matrix)]
    files: dict[str, Any] = {"confusion.csv": matrix_csv(classes, matrix)}
    for name, pair in pairs_out.items():
        lines.append(matrix_text(f"{name.replace('_vs_', ' vs ')} ({pair['source']})",
                                 pair["classes"], pair["matrix"]))
        files[f"confusion_{name}.csv"] = matrix_csv(pair["classes"], pair["matrix"])
    if raw is not None:
        b_matrix = confusion(y_true, np.concatenate(base_pred), classes)
        scores["baseline_accuracy"] = float(np.trace(b_matrix) / b_matrix.sum())
        scores["baseline_macro_f1"] = macro_f1(b_matrix)
        summary["baseline_accuracy"] = scores["baseline_accuracy"]
        files["confusion_baseline.csv"] = matrix_csv(classes, b_matrix)
        summary["baseline_macro_f1"] = scores["baseline_macro_f1"]
        lines.append(f"baseline ({baseline_what}, same folds): accuracy "
                     f"{scores['baseline_accuracy']:.4f}"
                     f", macro F1 {scores['baseline_macro_f1']:.4f}")
    if imp_names:
        order = np.argsort(-imp_mean)
        lines.append("permutation importance (accuracy drop): " + ", ".join(
            f"{imp_names[k]} {imp_mean[k]:.3f}" for k in order))
        files["importance.csv"] = "feature,mean,std\n" + "".join(
            f"{imp_names[k]},{imp_mean[k]:.6g},{imp_std[k]:.6g}\n" for k in order)
    files["evaluation.json"] = {"classes": classes, "confusion": matrix.tolist(),
                                "pairs": pairs_out, "scores": scores, "split": split}
    if settings.plots:
        from robodiag_ml.plots import confusion_figure, importance_figure

        files["confusion.png"] = confusion_figure(matrix, classes, pairs_out)
        if imp_names:
            files["importance.png"] = importance_figure(imp_names, imp_mean, imp_std)
    bundle = {"classes": classes, "confusion": matrix, "accuracy": accuracy,
              "macro_f1": scores["macro_f1"], "pairs": pairs_out,
              "importance_names": imp_names, "importance_mean": imp_mean}
    return {"ml_evaluation": bundle, "metrics": scores, "summary": summary,
            "files": files, "text": "\n".join(lines)}


# ---------------------------------------------------------------------------------- diagnose
def check_model_fits(info: dict[str, Any], robot: str, features_cfg: Any) -> None:
    """ConfigError when a registered model was trained for another robot or other features."""
    tags = info["tags"]
    where = f"model '{info['model_name']}' version {info['model_version']}"
    if tags.get(TAG_ROBOT) != robot:
        raise ConfigError(f"{where} was trained for robot '{tags.get(TAG_ROBOT)}', not "
                          f"'{robot}'; train one for this robot (+stage=train)")
    if tags.get(TAG_FEATURES) != dumps_tag(features_cfg):
        raise ConfigError(f"{where} was trained on other features ({tags.get(TAG_FEATURES)}); "
                          "use the features it was trained on or diagnose.model_version=<n> "
                          "of a model trained on these (+stage=train prints it)")


@stage(
    "ml.diagnose",
    needs={"ml_model": "ml_model", "diagnostic_current": "recording"},
    makes={"diagnosis": "diagnosis"},
    config=("robot", "features", "diagnose"),
    cache=False,
    check=_check_diagnose,
)
def diagnose(inputs: dict, cfg: Any, ctx: StageContext) -> dict:
    """Classify the current robot's diagnostic operations with the registered model."""
    settings = diagnose_settings(cfg.get("diagnose"))
    name = str(inputs["ml_model"]["registered_name"])
    if settings.model_version is not None:
        model, info = ctx.load_model(name, version=settings.model_version)
    else:
        model, info = ctx.load_model(name, alias=settings.model_alias)
    check_model_fits(info, _robot_name(cfg), _plain(cfg.features))
    trained_with = info["tags"].get(TAG_CLASSIFIER, "")
    if trained_with != inputs["ml_model"]["classifier"]:
        ctx.log(f"model '{name}' version {info['model_version']} is a {trained_with} model, not "
                f"the configured {inputs['ml_model']['classifier']} (the alias moves only to a "
                "better model); diagnose.model_version=<n> picks a version")
    extractor = _features(cfg).with_state(json.loads(info["tags"][TAG_STATE]))
    names = list(extractor.feature_names_)
    trained_on = [str(n) for n in getattr(model, "feature_names_in_", names)]
    if names != trained_on:
        raise DataError(f"model '{name}' version {info['model_version']} expects features "
                        f"{trained_on}, the extractor gives {names}")
    current: Recording = inputs["diagnostic_current"]
    X = _frame(extractor.transform(current), names)
    classes = [str(c) for c in model.classes_]
    pred = np.asarray(model.predict(X)).astype(str)
    per_class = {c: int((pred == c).sum()) for c in classes}
    counts = votes(model, X)
    if counts is not None:  # max-wins votes of the pair classifiers, summed over operations
        totals = counts.sum(axis=0)
        winner = classes[int(np.argmax(totals))]
        vote_map = {c: int(v) for c, v in zip(classes, totals, strict=True)}
        confidence = float(totals.max() / (len(X) * (len(classes) - 1)))
        how = f"{vote_map[winner]} of {len(X) * (len(classes) - 1)} pair votes"
    else:
        proba = np.asarray(model.predict_proba(X)).mean(axis=0)
        winner = classes[int(np.argmax(proba))]
        vote_map = per_class
        confidence = float(proba.max())
        how = f"mean probability {confidence:.3f}"
    summary = {
        "diagnosis": winner,
        "diagnosis_confidence": confidence,
        "diagnosis_votes": vote_map,
        "diagnosis_operations": per_class,
        "model_name": name,
        "model_version": info["model_version"],
        "model_alias": settings.model_alias if settings.model_version is None else None,
        "model_classifier": trained_with,
    }
    ref = (f"version {info['model_version']}" + (f" (alias {settings.model_alias})"
           if settings.model_version is None else ""))
    text = (f"diagnosis: {winner} ({how}; per operation: "
            + ", ".join(f"{c} {n}" for c, n in per_class.items() if n)
            + f") by model '{name}' {ref}, {len(X)} diagnostic operations")
    bundle = {"diagnosis": winner, "confidence": confidence, "classes": classes,
              "predictions": pred.tolist(), "model_version": info["model_version"]}
    return {"diagnosis": bundle,
            "metrics": {"diagnosis_confidence": confidence,
                        "model_version": float(info["model_version"])},
            "summary": summary, "files": {"diagnosis.json": summary}, "text": text}
