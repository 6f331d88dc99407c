"""The fitted SPC model: preprocessing, PCA, Xbar-R, T²/SPE and MPCA limits, one baseline bundle.

`fit_model` learns it from normal reference cycles; `to_bundle` / `from_bundle` turn it into the
``spc_baseline`` artifact (arrays + JSON, no pickles) and back, checking what it was learned on.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from robodiag.errors import DataError
from robodiag.recording import Recording
from robodiag.registry import create_from_config
from robodiag_spc.charts import T2SpeChart, XbarRChart
from robodiag_spc.mpca import DEFAULT_BLOCKS, MpcaChart
from robodiag_spc.preprocess import SpcChannels
from robodiag_spc.projection import PcaProjection

BASELINE_SCHEMA = "spc_baseline/2"
MIN_REFERENCE_CYCLES = 2

#: Learned attributes stored in the bundle, per component slot.
STATE = {
    "preprocess": ("joints_", "acc_channels_", "input_channels_", "channel_names_",
                   "channel_joints_", "tau_ref_", "shift_", "scale_"),
    "projection": ("mean_", "eigenvalues_", "all_components_", "components_",
                   "explained_variance_", "explained_variance_ratio_", "n_components_"),
    "chart": ("a2_", "d3_", "d4_", "center_", "rbar_", "sigma_", "ucl_", "lcl_", "r_ucl_",
              "r_lcl_"),
    "t2_spe": ("mean_trajectory_", "components_", "score_var_", "t2_stats_", "spe_stats_"),
    "mpca": ("edges_", "n_channels_", "n_reference_", "mean_", "scale_", "loadings_",
             "eigenvalues_", "loo_spe_"),
}


@dataclass
class SpcModel:
    """Everything `spc.detect` needs, fitted on normal cycles of one robot and task."""

    preprocess: SpcChannels
    projection: PcaProjection
    chart: XbarRChart
    t2_spe: T2SpeChart
    mpca: MpcaChart
    configs: dict[str, dict[str, Any]]
    robot: str
    n_samples: int
    sample_time: float
    n_reference_cycles: int


def _plain(node: Any) -> dict[str, Any]:
    from omegaconf import DictConfig, OmegaConf

    if isinstance(node, DictConfig):
        return OmegaConf.to_container(node, resolve=True)  # type: ignore[return-value]
    return dict(node)


def fit_model(reference: Recording, configs: dict[str, Any], robot: str) -> SpcModel:
    """Fit preprocessing, PCA, Xbar-R limits, T²/SPE and the batch model on normal cycles."""
    if reference.n_cycles < MIN_REFERENCE_CYCLES:
        raise DataError(
            f"spc baseline: {reference.n_cycles} reference cycle(s); at least "
            f"{MIN_REFERENCE_CYCLES} normal cycles are needed (paper 001 uses 30)"
        )
    plain = {slot: _plain(configs[slot]) for slot in ("preprocess", "projection", "chart")}
    pre = create_from_config("preprocess", plain["preprocess"], "preprocess").fit(reference)
    z = pre.transform(reference)
    proj = create_from_config("projection", plain["projection"], "projection").fit(z)
    chart = create_from_config("chart", plain["chart"], "chart")
    if not isinstance(chart, XbarRChart):
        name = plain["chart"].get("name")
        raise DataError(f"spc baseline: chart '{name}' is not an Xbar-R chart; use chart=xbar_r")
    chart.fit(proj.transform(z))
    t2 = T2SpeChart().fit(z, proj.components_)
    mpca = MpcaChart(blocks=min(DEFAULT_BLOCKS, reference.n_samples)).fit(z)
    return SpcModel(pre, proj, chart, t2, mpca, plain, robot, reference.n_samples,
                    float(reference.sample_time), reference.n_cycles)


def to_bundle(model: SpcModel) -> dict[str, Any]:
    """The ``spc_baseline`` artifact of `model`."""
    bundle: dict[str, Any] = {
        "schema": BASELINE_SCHEMA,
        "robot": model.robot,
        "n_samples": model.n_samples,
        "sample_time": model.sample_time,
        "n_reference_cycles": model.n_reference_cycles,
        "input_channels": list(model.preprocess.input_channels_),
        "channels": list(model.preprocess.channel_names_),
        "config": model.configs,
    }
    for slot, keys in STATE.items():
        obj = getattr(model, slot)
        state = {}
        for key in keys:
            value = getattr(obj, key)
            state[key.rstrip("_")] = value if isinstance(value, (np.ndarray, list)) else (
                value.item() if isinstance(value, np.generic) else value
            )
        bundle[slot] = state
    bundle["t2_spe"]["alpha"] = model.t2_spe.alpha
    bundle["mpca"]["blocks"] = model.mpca.blocks
    return bundle


def from_bundle(bundle: dict[str, Any]) -> SpcModel:
    """Rebuild the model from an ``spc_baseline`` artifact; DataError if it is not one."""
    if not isinstance(bundle, dict) or bundle.get("schema") != BASELINE_SCHEMA:
        found = bundle.get("schema") if isinstance(bundle, dict) else type(bundle).__name__
        raise DataError(
            f"spc baseline has schema {found!r}, expected '{BASELINE_SCHEMA}'; "
            "rebuild it with +stage=baseline force=true"
        )
    try:
        configs = bundle["config"]
        parts: dict[str, Any] = {}
        for slot in ("preprocess", "projection", "chart"):
            parts[slot] = create_from_config(slot, dict(configs[slot]), f"spc baseline {slot}")
        parts["t2_spe"] = T2SpeChart(alpha=float(bundle["t2_spe"]["alpha"]))
        parts["mpca"] = MpcaChart(blocks=int(bundle["mpca"]["blocks"]))
        for slot, keys in STATE.items():
            for key in keys:
                value = bundle[slot][key.rstrip("_")]
                if isinstance(value, np.ndarray) and value.dtype.kind in "US":
                    value = [str(v) for v in value]
                setattr(parts[slot], key, value)
        for key in ("joints_", "channel_joints_"):
            setattr(parts["preprocess"], key, [int(v) for v in getattr(parts["preprocess"], key)])
        for key in ("acc_channels_", "input_channels_", "channel_names_"):
            setattr(parts["preprocess"], key, [str(v) for v in getattr(parts["preprocess"], key)])
        parts["projection"].n_components_ = int(parts["projection"].n_components_)
        parts["t2_spe"].set_alpha(parts["t2_spe"].alpha)
        mpca = parts["mpca"]
        mpca.n_channels_, mpca.n_reference_ = int(mpca.n_channels_), int(mpca.n_reference_)
        mpca.set_limits(mpca.explained_variance, mpca.alpha_t2, mpca.alpha_spe)
        return SpcModel(
            configs=configs,
            robot=str(bundle["robot"]),
            n_samples=int(bundle["n_samples"]),
            sample_time=float(bundle["sample_time"]),
            n_reference_cycles=int(bundle["n_reference_cycles"]),
            **parts,
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise DataError(
            f"spc baseline is incomplete or corrupt ({type(exc).__name__}: {exc}); "
            "rebuild it with +stage=baseline force=true"
        ) from None


def check_compatible(model: SpcModel, rec: Recording, robot: str | None) -> None:
    """DataError if `rec` (or the configured `robot`) does not match what the baseline learned.

    NaN/inf in a channel the baseline uses is found while the channels are built
    (`SpcChannels.transform`), with the same one-line DataError.
    """
    where = rec.meta.get("source", "recording")
    rec_robot = rec.meta.get("robot")
    for name, origin in ((robot, "the configured robot"), (rec_robot, f"{where}")):
        if name is not None and model.robot and str(name) != model.robot:
            raise DataError(
                f"spc baseline was learned on robot '{model.robot}', but {origin} is "
                f"'{name}'; rebuild the baseline for '{name}' (+stage=baseline force=true)"
            )
    missing = [n for n in model.preprocess.input_channels_ if not rec.has(n)]
    if missing:
        raise DataError(
            f"{where} lacks channel(s) {', '.join(missing)} that the spc baseline was learned "
            f"on (it has: {', '.join(rec.channel_names)}); use recordings with the baseline's "
            "channels or rebuild the baseline"
        )
    if rec.n_samples != model.n_samples:
        raise DataError(
            f"{where} has {rec.n_samples} samples per cycle, the spc baseline {model.n_samples}; "
            "time-varying limits need cycles of the same task; re-acquire or rebuild the baseline"
        )
    if not np.isclose(rec.sample_time, model.sample_time, rtol=1e-9, atol=0.0):
        raise DataError(
            f"{where} is sampled every {rec.sample_time} s, the spc baseline every "
            f"{model.sample_time} s; resample or rebuild the baseline"
        )
