"""The ``spc`` config node of the detect stage: which chart judges, segments, T²/SPE thresholds."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from robodiag.errors import ConfigError
from robodiag.settings import read_settings
from robodiag_spc.mpca import check_share

JUDGES = ("xbar_r", "t2_spe", "mpca", "any", "loo_rms")


@dataclass
class SpcSettings:
    """Detect-stage settings, the ``spc`` group (presets: ``robodiag_spc/conf/spc/*.yaml``).

    Attributes:
        judge: chart family that decides an alarm: ``mpca`` (batch-level T² / SPE of whole
            cycles, multiway PCA, default), ``t2_spe`` (per-sample Hotelling T² / SPE),
            ``xbar_r`` (paper 001: Xbar chart with the rule set's warning thresholds) or
            ``any`` (any of the three), ``loo_rms`` (run-level leave-one-out limits of the
            per-joint RMS torque residual, for few references; chosen by itself below
            ``few_references``).
        segments: sub-tasks alarmed on their own: null (whole cycle), a number of equal
            segments, or a list of [start, stop) sample ranges.
        scale_thresholds: scale warning thresholds by a segment's share of the cycle.
        alpha: confidence of the T² and SPE limits.
        t2_threshold, spe_threshold: samples beyond the T² / SPE limit in a segment that raise
            an alarm.
        plot_cycles: at most this many cycles drawn in each chart.
        mpca_explained_variance: variance share of the batch components kept (judge mpca).
        mpca_alpha_t2, mpca_alpha_spe: confidence of the batch-level T² (F) and SPE limits.
        mpca_consecutive: consecutive cycles beyond a batch limit that raise an alarm.
        mpca_immediate_factor: a cycle beyond this multiple of a batch limit alarms at once
            (null: only runs of `mpca_consecutive` alarm).
        mpca_cusum_h: decision interval of the upper CUSUM of the batch SPE over cycles
            (log scale, standardised on the reference); null: no CUSUM.
        mpca_cusum_k, mpca_cusum_cap: its reference value and the most one cycle adds.
        center_ewma: λ of the Xbar chart's centre line following slow drift (each cycle the
            Xbar rules do not alarm moves it by λ towards that cycle); null: the reference
            centre for every cycle (paper 001).
        few_references: below this many reference cycles judge ``loo_rms`` decides.
        loo_factor: its limit, a multiple of the largest leave-one-out residual RMS.
        threshold_samples: the cycle length the count thresholds are for (shorter cycles
            scale them down); null: never scaled.
        motion_duration_tolerance, motion_path_tolerance: how far a cycle's duration and
            path may differ from the reference's before it is reported "motion differs".
    """

    # The default judge is batch-level multiway PCA (Nomikos & MacGregor 1994/1995): each cycle
    # is one point, so its limits include the twin's cycle-to-cycle spread (per-cycle friction
    # and mass), which per-sample limits pooled over all cycles miss. Chosen as the default
    # because on seed 0 it caught friction_j5 4/4 and raised no alarm on 100 normal cycles (its
    # settings fixed a priori, before any held-out seed); see docs/results.md, the judges.
    judge: str = "mpca"  # xbar_r (paper 001) | t2_spe (per sample) | mpca (per cycle) | any
    segments: Any = None  # null | number of equal sub-tasks | [[start, stop], ...] sample ranges
    scale_thresholds: bool = True  # thresholds scale with a segment's share of the cycle
    alpha: float = 0.999  # confidence of the per-sample T2 and SPE limits
    t2_threshold: int = 300  # samples beyond the T2 limit in a cycle that raise an alarm
    spe_threshold: int = 300  # samples beyond the SPE limit in a cycle that raise an alarm
    plot_cycles: int = 12  # cycles drawn per chart
    # batch components kept: fewest explaining 90 % (<= cycles - 2)
    mpca_explained_variance: float = 0.9
    mpca_alpha_t2: float = 0.999  # confidence of the batch T2 limit (F distribution)
    mpca_alpha_spe: float = 0.999  # confidence of the batch SPE limit (Box, leave-one-out)
    # Run rule of the batch chart. The twin's normal batch SPE has a heavier tail than Box's
    # limit assumes (skewness 1.4: the per-cycle friction/mass spread leaves some residual
    # outside a subspace learned from 30 cycles), so single normal cycles cross the 99.9 % limit
    # about 0.8 % of the time, up to 1.6x the limit. A cycle therefore alarms when it is the 2nd
    # or later of consecutive cycles beyond a limit, or at once beyond 3x a limit (friction_j5
    # is 27x-90x). Chosen on development seeds 0-20 (21 references x 100 normal cycles: 0
    # alarms; friction 100 %), then judged once on held-out seeds 21-50 (README, "False alarms").
    mpca_consecutive: int = 2  # consecutive cycles beyond a batch limit that raise an alarm
    mpca_immediate_factor: float | None = 3.0  # beyond this multiple: alarm at once (null: never)
    # Upper CUSUM of the batch SPE over the cycles of a recording, on the log scale standardised
    # by the reference's leave-one-out SPE: S = max(0, S + min(z - k, cap)), alarm while S > h.
    # For a weak persistent fault that keeps cycles just under the limit (the loose belt:
    # z ~ 2.5). The cap keeps a lone outlier (normal z up to 6.9) from reaching h. Chosen on
    # development seeds 0-20 (normal: S <= 3.5, no alarm; belt: alarmed within 11 cycles in 105
    # of 105 runs), then judged once on held-out seeds 51-70 (README).
    mpca_cusum_h: float | None = 8.0  # decision interval (null: no CUSUM)
    mpca_cusum_k: float = 1.0  # reference value (standard deviations of log SPE)
    mpca_cusum_cap: float = 3.0  # most one cycle can add
    # The Xbar chart's limits come from within-group ranges, so a slow common change of the
    # tracking errors (friction falling while the gearboxes warm up) moves Xbar beyond them
    # long before a fault would. λ 0.1: a memory of about 10 cycles (2.4 min on the DRV90L),
    # short against the warm-up (30 min time constant), long against one cycle's noise.
    center_ewma: float | None = None  # null: fixed reference centre (paper 001)
    # Few, short references: below this many reference cycles the batch and per-sample limits
    # cannot be estimated, and the run-level leave-one-out judge loo_rms decides (0: never).
    few_references: int = 10
    # loo_rms limit: this multiple of the largest leave-one-out per-joint RMS torque residual
    # of the references (3: the voraus-AD excerpt's friction run is 1.9x-3.3x its limit, its
    # normal runs at most 0.8x, docs/own-data.md).
    loo_factor: float = 3.0
    # The per-sample count thresholds (t2/spe_threshold, the rule set's) are for cycles of this
    # many samples; shorter cycles scale them down by their length (null: never scaled).
    threshold_samples: int | None = 2411
    # A cycle whose motion differs from the reference's after alignment is not judged: its
    # duration differs by more than this share, or its path by more than this share of the
    # reference's travel (RMS).
    motion_duration_tolerance: float = 0.1
    motion_path_tolerance: float = 0.05
    # Bounded time warp: each cycle is also scaled in time, by at most this share (0.1: a
    # cycle recorded 10 % faster or slower), to fit the reference's motion before it is
    # checked and judged (0: off, shifts only).
    motion_warp: float = 0.0


def parse_settings(node: Any) -> SpcSettings:
    """Validate the ``spc`` node; ConfigError naming the bad key and the allowed ones."""
    settings = read_settings(node, SpcSettings, "spc")
    if settings.judge not in JUDGES:
        raise ConfigError(f"spc.judge: '{settings.judge}' is not one of {', '.join(JUDGES)}")
    if not isinstance(settings.scale_thresholds, bool):
        raise ConfigError(f"spc.scale_thresholds: {settings.scale_thresholds!r} is not a bool")
    if isinstance(settings.alpha, bool) or not isinstance(settings.alpha, (int, float)) or not (
        0.5 <= settings.alpha < 1
    ):
        raise ConfigError(f"spc.alpha: must be in [0.5, 1), got {settings.alpha!r}")
    check_share("spc.mpca_explained_variance", settings.mpca_explained_variance, 0.0, 1.0, True)
    check_share("spc.mpca_alpha_t2", settings.mpca_alpha_t2, 0.5, 1.0, False)
    check_share("spc.mpca_alpha_spe", settings.mpca_alpha_spe, 0.5, 1.0, False)
    if isinstance(settings.mpca_consecutive, bool) or not isinstance(
        settings.mpca_consecutive, int
    ) or settings.mpca_consecutive < 1:
        raise ConfigError(
            f"spc.mpca_consecutive: must be an integer >= 1, got {settings.mpca_consecutive!r}"
        )
    factor = settings.mpca_immediate_factor
    if factor is not None and (
        isinstance(factor, bool) or not isinstance(factor, (int, float)) or not factor > 1
    ):
        raise ConfigError(
            f"spc.mpca_immediate_factor: must be a number > 1 or null, got {factor!r}"
        )
    for key, lo in (("mpca_cusum_h", 0.0), ("mpca_cusum_k", 0.0), ("mpca_cusum_cap", 0.0)):
        value = getattr(settings, key)
        if value is None and key == "mpca_cusum_h":
            continue
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
            lo < value < float("inf")
        ):
            raise ConfigError(f"spc.{key}: must be a finite number > {lo:g}, got {value!r}"
                              + (" (null turns the CUSUM off)" if key == "mpca_cusum_h" else ""))
    lam = settings.center_ewma
    if lam is not None and (
        isinstance(lam, bool) or not isinstance(lam, (int, float)) or not 0 < lam <= 1
    ):
        raise ConfigError(f"spc.center_ewma: must be a number in (0, 1] or null, got {lam!r}")
    for key in ("loo_factor", "motion_duration_tolerance", "motion_path_tolerance"):
        value = getattr(settings, key)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
            raise ConfigError(f"spc.{key}: must be a number > 0, got {value!r}")
    warp = settings.motion_warp
    if isinstance(warp, bool) or not isinstance(warp, (int, float)) or not 0 <= warp < 0.5:
        raise ConfigError(f"spc.motion_warp: must be a share in [0, 0.5) (0: off), got {warp!r}")
    thr = settings.threshold_samples
    if thr is not None and (isinstance(thr, bool) or not isinstance(thr, int) or thr < 1):
        raise ConfigError(f"spc.threshold_samples: must be an integer >= 1 or null, got {thr!r}")
    for key in ("t2_threshold", "spe_threshold", "plot_cycles", "few_references"):
        value = getattr(settings, key)
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise ConfigError(f"spc.{key}: must be an integer >= 0, got {value!r}")
    return settings
