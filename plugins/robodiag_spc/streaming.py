"""Judging cycles one at a time as they complete, with the batch stage's own functions.

`CycleJudge` keeps what links a cycle to the ones before it in ``spc.detect`` (the Xbar
centre following drift, the run of cycles beyond the batch limits, the CUSUM of the batch
SPE) and judges each new cycle with `scan`, the rule set, `segment_alarms`, `batch_alarms`,
`cusum_alarms` and `report.table_rows`: its rows equal those of ``spc.detect`` on the same
cycles in the same order.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robodiag.recording import Recording
from robodiag_spc import report
from robodiag_spc.detection import (
    Monitored,
    batch_alarms,
    cusum_alarms,
    parse_segments,
    scan,
    segment_alarms,
)
from robodiag_spc.model import SpcModel

#: Batch statistics kept for the run rule (runs longer than this count as this long).
RUN_CAP = 10000


class CycleJudge:
    """``spc.detect``'s verdict for one cycle at a time, state carried from cycle to cycle."""

    def __init__(self, model: SpcModel, rules: Any, settings: Any) -> None:
        self.model, self.rules, self.settings = model, rules, settings
        self.segments = parse_segments(settings.segments, model.n_samples)
        model.t2_spe.set_alpha(settings.alpha)
        model.mpca.set_limits(settings.mpca_explained_variance, settings.mpca_alpha_t2,
                              settings.mpca_alpha_spe)
        k = model.projection.n_components_
        self.prefix = [f"pc{c + 1}." if k > 1 else "" for c in range(k)]
        self.rule_thr = {f"{self.prefix[c]}rule{r}": float(t)
                         for r, t in rules.alarm_thresholds().items() for c in range(k)}
        self.center = model.chart.center_.T.copy()  # (k, G), moves with center_ewma
        self.run_t2: list[float] = []  # batch T2 / SPE of the current run beyond the limits
        self.run_spe: list[float] = []
        self.cusum = 0.0
        self.channels = list(model.preprocess.channel_names_)
        self.joints = list(model.preprocess.channel_joints_)

    def _named(self, flags: dict[int, np.ndarray]) -> dict[str, np.ndarray]:
        k = len(self.prefix)
        return {f"{self.prefix[c]}rule{r}": f[:, c] for r, f in flags.items() for c in range(k)}

    def _xbar_alarms(self, flags: dict[int, np.ndarray]) -> list[dict]:
        s, n = self.settings, self.model.chart.n
        return segment_alarms(self._named(flags), self.rule_thr, self.segments, n - 1,
                              self.model.n_samples, s.scale_thresholds)

    def _chart(self, y: np.ndarray) -> Monitored:
        """The Xbar-R chart of one cycle against the current centre (`monitor`, one step)."""
        chart, lam = self.model.chart, self.settings.center_ewma
        xbar, r = chart.groups(y)
        xbar_t = np.moveaxis(xbar, 2, 1)
        sigma = chart.sigma_.T
        center = np.broadcast_to(chart.center_.T, xbar_t.shape).copy()
        if lam is None:
            flags = self.rules.flags(xbar_t, chart.center_.T, sigma)
        else:
            center[0] = self.center
            flags = self.rules.flags(xbar_t[0:1], self.center, sigma)
            if not self._xbar_alarms(flags):
                self.center = (1.0 - lam) * self.center + lam * xbar_t[0]
        out_x, out_r = chart.beyond(xbar - np.moveaxis(center, 1, 2) + chart.center_, r)
        return Monitored(y, xbar_t, np.moveaxis(r, 2, 1), np.moveaxis(out_x, 2, 1),
                         np.moveaxis(out_r, 2, 1), flags, center)

    def _batch(self, t2: float, spe: float) -> tuple[list[dict], float]:
        """Batch-chart and CUSUM alarms of the newest cycle; its CUSUM sum."""
        s, mpca, n = self.settings, self.model.mpca, self.model.n_samples
        beyond = t2 > mpca.t2_limit_ or spe > mpca.spe_limit_
        if not beyond:
            self.run_t2, self.run_spe = [], []
        self.run_t2 = (self.run_t2 + [t2])[-RUN_CAP:]
        self.run_spe = (self.run_spe + [spe])[-RUN_CAP:]
        last = len(self.run_t2) - 1
        alarms = [a for a in batch_alarms(np.array(self.run_t2), np.array(self.run_spe),
                                          mpca.t2_limit_, mpca.spe_limit_, n,
                                          s.mpca_consecutive, s.mpca_immediate_factor)
                  if a["cycle"] == last]
        step = np.minimum(mpca.spe_scores(np.array([spe])) - s.mpca_cusum_k, s.mpca_cusum_cap)
        self.cusum = max(0.0, self.cusum + float(step[0]))
        if s.mpca_cusum_h is not None:
            alarms += cusum_alarms(np.array([self.cusum]), s.mpca_cusum_h, n)
        for a in alarms:
            a["cycle"] = 0
        return alarms, self.cusum

    def judge(self, rec: Recording, cycle: int) -> dict[str, Any]:
        """The detect table's row of the one cycle of `rec` (numbered `cycle`) and its alarms."""
        s, model = self.settings, self.model
        scanned = scan(model, rec, sample_contributions=s.judge != "mpca")
        t2, spe, batch_t2, batch_spe = (scanned.t2, scanned.spe, scanned.batch_t2,
                                        scanned.batch_spe)
        if t2 is None or spe is None or batch_t2 is None or batch_spe is None:
            raise RuntimeError("scan with charts gives T2, SPE and their batch statistics")
        mon = self._chart(scanned.y)
        t2_beyond: np.ndarray = np.asarray(t2 > model.t2_spe.t2_limit_)
        spe_beyond: np.ndarray = np.asarray(spe > model.t2_spe.spe_limit_)
        xbar_alarms = self._xbar_alarms(mon.flags)
        t2_alarms = segment_alarms(
            {"t2": t2_beyond, "spe": spe_beyond},
            {"t2": float(s.t2_threshold), "spe": float(s.spe_threshold)},
            self.segments, 0, model.n_samples, s.scale_thresholds)
        mpca_alarms, sums = self._batch(float(batch_t2[0]), float(batch_spe[0]))
        judged = {"xbar_r": xbar_alarms, "t2_spe": t2_alarms, "mpca": mpca_alarms,
                  "any": xbar_alarms + t2_alarms + mpca_alarms}
        alarms = sorted(judged[s.judge], key=lambda a: (a["cycle"], a["sample"]))
        for alarm in alarms:
            alarm["time_s"] = round(alarm["sample"] * rec.sample_time, 4)
        contributions: Any = scanned.contributions  # None for mpca: the batch shares instead
        if s.judge == "mpca":
            contributions = scanned.batch_contributions
        elif s.judge == "any":
            by_batch = bool(mpca_alarms) and not (
                t2_beyond.sum() > s.t2_threshold or spe_beyond.sum() > s.spe_threshold)
            if by_batch:
                contributions = scanned.batch_contributions
        batch = {"t2": batch_t2, "spe": batch_spe, "cusum": np.array([sums])}
        row = report.table_rows(rec, mon, self.rules, t2_beyond, spe_beyond, alarms,
                                contributions, self.channels, self.joints, rec.sample_time,
                                batch)[0]
        row["cycle"] = int(cycle)
        for alarm in alarms:
            alarm["cycle"] = int(cycle)
        return {"row": row, "alarms": alarms}
