"""Running a fitted SPC model over cycles: chart values, rule flags and segment alarms."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from robodiag.errors import ConfigError
from robodiag.recording import Recording
from robodiag_spc.model import SpcModel
from robodiag_spc.preprocess import SpcChannels
from robodiag_spc.projection import PcaProjection
from robodiag_spc.settings import SpcSettings

#: Cycles per chunk of `scan` (4 x 2411 samples x 19 channels: 1.5 MB, so that a chunk and its
#: deviations from the mean trajectory stay in a 2 MB L2 cache).
SCAN_CHUNK = 4


@dataclass
class Monitored:
    """Chart series of some cycles under a fitted model (k = PCA components, G = groups)."""

    y: np.ndarray  # (cycles, samples, k) PCA scores
    xbar: np.ndarray  # (cycles, k, G) running group means
    r: np.ndarray  # (cycles, k, G) running group ranges
    xbar_beyond: np.ndarray  # (cycles, k, G) outside the Xbar limits
    r_beyond: np.ndarray  # (cycles, k, G) outside the R limits
    flags: dict[int, np.ndarray]  # rule -> (cycles, k, G)
    center: np.ndarray  # (cycles, k, G) the centre line each cycle was judged against


@dataclass
class Scanned:
    """Everything `spc.detect` computes per sample and per cycle from the 19 channels."""

    y: np.ndarray  # (cycles, samples, k) PCA scores
    t2: np.ndarray | None = None  # (cycles, samples) per-sample Hotelling T²
    spe: np.ndarray | None = None  # (cycles, samples) per-sample SPE
    contributions: np.ndarray | None = None  # (cycles, channels) per-sample T²/SPE shares
    batch_t2: np.ndarray | None = None  # (cycles,) batch-level (MPCA) T²
    batch_spe: np.ndarray | None = None  # (cycles,) batch-level SPE
    batch_contributions: np.ndarray | None = None  # (cycles, channels) MPCA shares


def scan(model: SpcModel, rec: Recording, charts: bool = True,
         sample_contributions: bool = True) -> Scanned:
    """PCA scores and (with `charts`) T²/SPE, MPCA statistics and contributions of `rec`.

    `sample_contributions=False` skips the per-sample T²/SPE contributions (left None), which
    the batch-level judge does not use. `charts=False` gives the scores alone; they are then
    computed straight from the raw samples (`SpcChannels.scores`), equal to the scores of the
    channels up to rounding.

    The normalised channels are built a few cycles at a time (`SpcChannels.chunks`,
    `SCAN_CHUNK` cycles) and every per-sample statistic and the MPCA block means are taken while
    they are in cache, so no full-size copy of them is ever made; the block means of all cycles
    are then projected once for the batch statistics and contributions. When
    the PCA and T²/SPE charts share orthonormal components, the deviations from the mean
    trajectory give the scores, T² and SPE in one pass (equal to the charts' own up to rounding).
    Limits must be set first (`T2SpeChart.set_alpha`, `MpcaChart.set_limits`): the
    contributions depend on which samples and cycles are beyond them.
    """
    n, s = rec.n_cycles, rec.n_samples
    k, n_ch = model.projection.n_components_, len(model.preprocess.channel_names_)
    if not charts and _linear(model):
        return Scanned(y=_scores(model, rec))
    out = Scanned(y=np.empty((n, s, k)))
    if charts:
        out.t2, out.spe = np.empty((n, s)), np.empty((n, s))
        if sample_contributions:
            out.contributions = np.empty((n, n_ch))
    t2_chart, mpca = model.t2_spe, model.mpca
    to_t2 = _t2_offset(model) if charts else None
    direct = charts and to_t2 is not None and t2_chart.orthonormal
    dev: np.ndarray = np.empty(0)
    rows: np.ndarray | None = None  # (cycles, blocks x channels) MPCA batch rows
    for cycles, z in model.preprocess.chunks(rec, SCAN_CHUNK):
        if not charts:
            out.y[cycles] = model.projection.transform(z)
            continue
        if direct:  # the deviations from the mean trajectory give scores, T² and SPE at once
            assert to_t2 is not None
            if dev.shape != z.shape:
                dev = np.empty(z.shape)
            t2, spe = t2_chart.deviation_statistics(
                np.subtract(z, t2_chart.mean_trajectory_, out=dev), out.y[cycles])
            out.y[cycles] -= to_t2
        else:
            out.y[cycles] = model.projection.transform(z)
            t2, spe = t2_chart.statistics(z)
        assert out.t2 is not None and out.spe is not None
        out.t2[cycles], out.spe[cycles] = t2, spe
        if out.contributions is not None:
            out.contributions[cycles] = t2_chart.contributions(
                z, t2 > t2_chart.t2_limit_, spe > t2_chart.spe_limit_)
        part = mpca.rows(z)  # the cycles' block means: all the batch chart reads
        if rows is None:
            rows = np.empty((n, part.shape[1]))
        rows[cycles] = part
    if charts and rows is not None:  # every cycle's batch statistics and contributions at once
        out.batch_t2, out.batch_spe, out.batch_contributions = mpca.judged_of(rows)
    elif charts:  # no cycle
        out.batch_t2, out.batch_spe = np.empty(0), np.empty(0)
        out.batch_contributions = np.empty((0, n_ch))
    return out


def _t2_offset(model: SpcModel) -> np.ndarray | None:
    """c(T) with T²/SPE scores = PCA scores + c(T), when both charts share the components."""
    proj, t2_chart = model.projection, model.t2_spe
    if not isinstance(proj, PcaProjection) or not np.array_equal(proj.components_,
                                                                 t2_chart.components_):
        return None
    return (proj.mean_ - t2_chart.mean_trajectory_) @ proj.components_.T


def _linear(model: SpcModel) -> bool:
    """Whether the PCA scores are a linear map of the raw samples (no vibration channels)."""
    return (isinstance(model.projection, PcaProjection)
            and isinstance(model.preprocess, SpcChannels)
            and not model.preprocess.vibration_channels_)


def _scores(model: SpcModel, rec: Recording) -> np.ndarray:
    """PCA scores straight from the raw samples: the channel mixing folded into the loadings."""
    proj = model.projection
    y = model.preprocess.scores(rec, proj.components_)
    y -= proj.mean_ @ proj.components_.T
    return y


def monitor(model: SpcModel, y: np.ndarray, rules: Any,
            center_ewma: float | None = SpcSettings.center_ewma,
            alarmed: Callable[[dict[int, np.ndarray]], bool] | None = None) -> Monitored:
    """Chart the PCA scores `y` (cycles, samples, k): Xbar-R groups, limits, rule flags.

    With `center_ewma` (λ), the centre line follows slow drift: the cycles are judged in turn,
    and after each cycle that `alarmed` (its rule flags, (1, k, G) per rule) does not alarm,
    centre ← (1 − λ) centre + λ Xbar of that cycle. Alarmed cycles leave it unchanged, so a
    fault that appears from one cycle to the next keeps alarming; the zone sigma stays the
    reference's. Without it (the ``spc.center_ewma`` default), every cycle is judged against
    the reference centre (paper 001).
    """
    chart = model.chart
    xbar, r = chart.groups(y)
    xbar_t = np.moveaxis(xbar, 2, 1)
    sigma = chart.sigma_.T
    center = np.broadcast_to(chart.center_.T, xbar_t.shape).copy()
    if center_ewma is None or xbar_t.shape[0] == 0:
        flags = rules.flags(xbar_t, chart.center_.T, sigma)
    else:
        if alarmed is None:
            raise ValueError("monitor: an adaptive centre needs the alarm decision `alarmed`")
        current = chart.center_.T.copy()
        per_cycle = []
        for c in range(xbar_t.shape[0]):  # one pass per cycle, vectorised over its groups
            center[c] = current
            one = rules.flags(xbar_t[c : c + 1], current, sigma)
            per_cycle.append(one)
            if not alarmed(one):
                current = (1.0 - center_ewma) * current + center_ewma * xbar_t[c]
        flags = {rule: np.concatenate([f[rule] for f in per_cycle]) for rule in per_cycle[0]}
    # the chart's own limits, moved with the centre each cycle was judged against
    out_x, out_r = chart.beyond(xbar - np.moveaxis(center, 1, 2) + chart.center_, r)
    out_x = np.moveaxis(out_x, 2, 1)
    return Monitored(y, xbar_t, np.moveaxis(r, 2, 1), out_x, np.moveaxis(out_r, 2, 1), flags,
                     center)


def parse_segments(segments: Any, n_samples: int) -> list[tuple[int, int]]:
    """Sub-task segments as [start, stop) sample ranges: None (whole cycle), a count, or ranges."""
    if segments is None:
        return [(0, n_samples)]
    if isinstance(segments, int) and not isinstance(segments, bool):
        if not 1 <= segments <= n_samples:
            raise ConfigError(f"spc.segments: {segments} segments for {n_samples} samples")
        edges = np.linspace(0, n_samples, segments + 1).round().astype(int)
        return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:], strict=True)]
    try:
        ranges = [(int(a), int(b)) for a, b in segments]
    except (TypeError, ValueError):
        raise ConfigError(
            f"spc.segments: {segments!r} must be null, a number of equal segments, or a list of "
            "[start, stop] sample ranges"
        ) from None
    for a, b in ranges:
        if not 0 <= a < b <= n_samples:
            raise ConfigError(
                f"spc.segments: range [{a}, {b}] is not inside 0..{n_samples} with start < stop"
            )
    return ranges


def segment_alarms(
    flags: dict[str, np.ndarray],
    thresholds: dict[str, float],
    segments: list[tuple[int, int]],
    offset: int,
    n_samples: int,
    scale: bool,
) -> list[dict[str, Any]]:
    """Alarms per cycle, segment and source: a source's count in a segment exceeds its threshold.

    `flags` are (cycles, L) bool per source, point `i` ending at sample `i + offset`. A point
    belongs to the segment holding that sample. With `scale`, thresholds scale with the
    segment's share of the cycle. Returns one record per alarm (cycle, segment, source, count,
    threshold, sample at which the running count first exceeded the threshold).
    """
    alarms: list[dict[str, Any]] = []
    for seg, (a, b) in enumerate(segments):
        lo, hi = max(a - offset, 0), max(b - offset, 0)
        factor = (b - a) / n_samples if scale else 1.0
        for source, limit in thresholds.items():
            part = flags[source][:, lo:hi]
            if part.shape[1] == 0:
                continue
            running = np.cumsum(part, axis=1)
            crossed = running > limit * factor
            for cyc in np.flatnonzero(crossed[:, -1]):
                alarms.append({
                    "cycle": int(cyc),
                    "segment": seg,
                    "source": source,
                    "count": int(running[cyc, -1]),
                    "threshold": round(limit * factor, 3),
                    "sample": int(lo + crossed[cyc].argmax() + offset),
                })
    return alarms


def run_lengths(beyond: np.ndarray) -> np.ndarray:
    """Length of the run of consecutive True values ending at each position of a 1-D array."""
    idx = np.arange(beyond.size)
    last_false = np.maximum.accumulate(np.where(beyond, -1, idx))
    return np.where(beyond, idx - last_false, 0)


def batch_alarms(t2: np.ndarray, spe: np.ndarray, t2_limit: float, spe_limit: float,
                 n_samples: int, consecutive: int = 1,
                 immediate_factor: float | None = None) -> list[dict[str, Any]]:
    """Alarms of the batch-level chart, one per alarmed cycle and statistic beyond its limit.

    A cycle is beyond when its T² or SPE is over its limit. It alarms when it ends a run of
    `consecutive` cycles beyond (a run rule: a lone normal outlier does not alarm, a persistent
    fault does), or at once when a statistic exceeds `immediate_factor` times its limit. A
    batch statistic is known once the cycle is complete, so the alarm's sample is the last one;
    it covers the whole cycle (segment 0) whatever ``spc.segments`` says.
    """
    values = {"mpca_t2": (np.asarray(t2, dtype=np.float64), t2_limit),
              "mpca_spe": (np.asarray(spe, dtype=np.float64), spe_limit)}
    beyond = {src: stat > limit for src, (stat, limit) in values.items()}
    with np.errstate(divide="ignore", invalid="ignore"):  # a zero limit: beyond by any amount
        ratios = {src: np.where(beyond[src], stat / limit, 0.0)
                  for src, (stat, limit) in values.items()}
    runs = run_lengths(beyond["mpca_t2"] | beyond["mpca_spe"])
    far = {src: r > immediate_factor if immediate_factor is not None else np.zeros(r.shape, bool)
           for src, r in ratios.items()}
    alarmed = (runs >= consecutive) | far["mpca_t2"] | far["mpca_spe"]
    alarms: list[dict[str, Any]] = []
    for cyc in np.flatnonzero(alarmed):
        for source, (stat, limit) in values.items():
            if not beyond[source][cyc]:
                continue
            if runs[cyc] >= consecutive:
                why = f"{runs[cyc]} consecutive cycle(s) beyond"
            elif far[source][cyc]:
                why = f"{ratios[source][cyc]:.1f}x its limit"
            else:
                why = "the other statistic is far beyond its limit"
            alarms.append({"cycle": int(cyc), "segment": 0, "source": source,
                           "count": int(runs[cyc]), "value": round(float(stat[cyc]), 4),
                           "threshold": round(float(limit), 4), "reason": why,
                           "sample": n_samples - 1})
    return alarms


def cusum(scores: np.ndarray, k: float, cap: float) -> np.ndarray:
    """Upper CUSUM over cycles, S_i = max(0, S_{i-1} + min(z_i − k, cap)), S_{-1} = 0.

    The cap bounds what one cycle adds, so a lone outlier cannot carry S over the decision
    interval, while a persistent shift of the scores adds about (shift − k) per cycle.
    """
    s, out = 0.0, np.empty(len(scores))
    for i, step in enumerate(np.minimum(np.asarray(scores, dtype=np.float64) - k, cap)):
        s = max(0.0, s + float(step))  # one step per cycle (not per sample)
        out[i] = s
    return out


def cusum_alarms(sums: np.ndarray, h: float, n_samples: int) -> list[dict[str, Any]]:
    """Alarms of the batch SPE CUSUM: every cycle whose sum exceeds the decision interval h."""
    return [{"cycle": int(cyc), "segment": 0, "source": "mpca_cusum", "count": 1,
             "value": round(float(sums[cyc]), 4), "threshold": float(h),
             "reason": f"CUSUM of the batch SPE {sums[cyc]:.1f} > {h:g}",
             "sample": n_samples - 1} for cyc in np.flatnonzero(sums > h)]
