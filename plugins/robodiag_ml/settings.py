"""The ``train``, ``evaluate`` and ``diagnose`` config groups: keys, types, defaults, checks.

Each ``*Settings`` dataclass is its group's schema (Hydra merges the config onto it while
composing) and the typed settings its stages get: the one source of keys, types and defaults.
``*_settings(cfg)`` read a node through the core's reader and check the values' ranges.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from robodiag.errors import ConfigError
from robodiag.settings import read_settings

METRICS = ("accuracy", "macro_f1")
BASELINES = ("none", "raw", "stats_forest")
CALIBRATIONS = ("sigmoid", "isotonic")


@dataclass
class TrainSettings:
    """``train`` (ml.train): seeded stratified split of the labelled operations (paper 001
    §4.3: 120 per class, 75/25). The model is registered in MLflow as ``model_name`` (null:
    robodiag-<robot>); alias ``alias`` moves to it only when it beats the alias holder on
    ``metric`` (accuracy | macro_f1, on the validation split). ``classes``: null for every
    class in the data, or a list (each must have operations).

    On fleet operations (ml.fleet_train) the training units are split into
    ``calibration_folds`` groups (>= 2 units each, >= ``min_calibration_units`` in all); the
    predictions on each group come from a fit on the others and calibrate the probabilities
    (``calibration``: sigmoid | isotonic) and set the novelty threshold: ``novelty_margin`` x
    the ``novelty_quantile`` of those held-out units' novelty scores. ``metric`` is then the
    held-out-unit score; a tie goes to the newer model when its ECE is no worse."""

    test_size: float = 0.25
    seed: int = 0
    classes: list[str] | None = None
    metric: str = "accuracy"
    model_name: str | None = None
    alias: str = "champion"
    calibration_folds: int = 4
    calibration: str = "sigmoid"
    min_calibration_units: int = 8
    novelty_quantile: float = 0.99
    novelty_margin: float = 2.0


@dataclass
class EvaluateSettings:
    """``evaluate`` (ml.evaluate): scores on held-out operations. ``cv_folds`` 0: one seeded
    stratified holdout of ``test_size``; k >= 2: seeded stratified k-fold (every operation
    tested once). Features and classifier are fitted inside each training fold only.
    ``baseline: stats_forest`` scores a 500-tree random forest on the channel statistics
    of ``robodiag_ml.statistics`` (every channel) in the same folds, and
    ``baseline: raw`` a standardised SVC on the flattened raw samples of
    ``baseline_channels`` (null: the features' channels) in the same folds;
    ``importance_repeats``: permutation importance repeats per fold (0: off).
    On fleet operations (stage ml.fleet_evaluate) ``group_folds`` groups of units are held out
    in turn (GroupKFold on the unit, stratified by class and severity)."""

    test_size: float = 0.25
    cv_folds: int = 0
    seed: int = 0
    classes: list[str] | None = None
    baseline: str = "none"
    baseline_channels: list[str] | None = None
    importance_repeats: int = 10
    plots: bool = True
    group_folds: int = 3


@dataclass
class DiagnoseSettings:
    """``diagnose`` (ml.diagnose): the registered model (robodiag-<robot>, see train) that
    classifies the current robot's diagnostic operations: by ``model_alias``, or by version
    when ``model_version`` is set. ``alarm``: detection alarmed on this robot (a detection
    follow-up sets it): a ``normal`` answer is then ``unknown`` on the joint detection named."""

    model_alias: str = "champion"
    model_version: int | None = None
    alarm: bool = False


_NAME = re.compile(r"^[A-Za-z0-9_.\-]+$")


def _values(node: Any, schema: type, group: str) -> dict[str, Any]:
    """The group's node read by the core (keys, types), as a dict of every field."""
    return asdict(read_settings(node, schema, group))


def _int(values: Mapping[str, Any], group: str, key: str, low: int) -> int:
    value = values[key]
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(f"{group}.{key} must be an integer >= {low}, got {value!r}")
    return value


def _fraction(values: Mapping[str, Any], group: str) -> float:
    value = values["test_size"]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value < 1:
        raise ConfigError(f"{group}.test_size must be a fraction in (0, 1) (paper: 0.25), got "
                          f"{value!r}")
    return float(value)


def _classes(values: Mapping[str, Any], group: str) -> list[str] | None:
    value = values["classes"]
    if value is None:
        return None
    if not isinstance(value, list) or len(value) < 2 or not all(isinstance(c, str) for c in value):
        raise ConfigError(f"{group}.classes must be null (every class of the data) or a list of "
                          f">= 2 class names, got {value!r}")
    return list(value)


def _name(value: Any, where: str) -> str:
    if not isinstance(value, str) or not _NAME.match(value):
        raise ConfigError(f"{where} must be a plain name (letters, digits, '_', '.', '-'), got "
                          f"{value!r}")
    return value


def _margin(value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not 1 <= value < 100:
        raise ConfigError(f"train.novelty_margin must be a factor in [1, 100), got {value!r}")
    return float(value)


def train_settings(cfg: Any) -> TrainSettings:
    """The ``train`` node as TrainSettings, checked (defaults for absent keys)."""
    values = _values(cfg, TrainSettings, "train")
    if values["metric"] not in METRICS:
        raise ConfigError(f"train.metric '{values['metric']}' is unknown; choose "
                          f"{', '.join(METRICS)}")
    model_name = values["model_name"]
    if values["calibration"] not in CALIBRATIONS:
        raise ConfigError(f"train.calibration '{values['calibration']}' is unknown; choose "
                          f"{', '.join(CALIBRATIONS)}")
    quantile = values["novelty_quantile"]
    if isinstance(quantile, bool) or not isinstance(quantile, (int, float)) or not (
            0.5 <= quantile < 1):
        raise ConfigError(f"train.novelty_quantile must be in [0.5, 1), got {quantile!r}")
    return TrainSettings(
        test_size=_fraction(values, "train"),
        seed=_int(values, "train", "seed", 0),
        classes=_classes(values, "train"),
        metric=values["metric"],
        model_name=None if model_name is None else _name(model_name, "train.model_name"),
        alias=_name(values["alias"], "train.alias"),
        calibration_folds=_int(values, "train", "calibration_folds", 2),
        calibration=values["calibration"],
        min_calibration_units=_int(values, "train", "min_calibration_units", 2),
        novelty_quantile=float(quantile),
        novelty_margin=_margin(values["novelty_margin"]),
    )


def evaluate_settings(cfg: Any) -> EvaluateSettings:
    """The ``evaluate`` node as EvaluateSettings, checked (defaults for absent keys)."""
    values = _values(cfg, EvaluateSettings, "evaluate")
    folds = _int(values, "evaluate", "cv_folds", 0)
    if folds == 1:
        raise ConfigError("evaluate.cv_folds must be 0 (holdout, evaluate.test_size) or >= 2")
    if values["baseline"] not in BASELINES:
        raise ConfigError(f"evaluate.baseline '{values['baseline']}' is unknown; choose "
                          f"{', '.join(BASELINES)}")
    channels = values["baseline_channels"]
    if channels is not None and (
        not isinstance(channels, list) or not all(isinstance(c, str) for c in channels)
    ):
        raise ConfigError(f"evaluate.baseline_channels must be null or a list of channel "
                          f"selectors, got {channels!r}")
    if not isinstance(values["plots"], bool):
        raise ConfigError(f"evaluate.plots must be true or false, got {values['plots']!r}")
    return EvaluateSettings(
        test_size=_fraction(values, "evaluate"),
        cv_folds=folds,
        seed=_int(values, "evaluate", "seed", 0),
        classes=_classes(values, "evaluate"),
        baseline=values["baseline"],
        baseline_channels=channels,
        importance_repeats=_int(values, "evaluate", "importance_repeats", 0),
        plots=values["plots"],
        group_folds=_int(values, "evaluate", "group_folds", 2),
    )


def diagnose_settings(cfg: Any) -> DiagnoseSettings:
    """The ``diagnose`` node as DiagnoseSettings, checked (defaults for absent keys)."""
    values = _values(cfg, DiagnoseSettings, "diagnose")
    version = values["model_version"]
    if version is not None:
        version = _int(values, "diagnose", "model_version", 1)
    if not isinstance(values["alarm"], bool):
        raise ConfigError(f"diagnose.alarm must be true or false, got {values['alarm']!r}")
    return DiagnoseSettings(
        model_alias=_name(values["model_alias"], "diagnose.model_alias"),
        model_version=version,
        alarm=values["alarm"],
    )
