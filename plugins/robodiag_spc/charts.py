"""Charts: time-varying Xbar-R (paper 001 §3.1.3), Hotelling T² and SPE on the PCA model."""

from __future__ import annotations

import numpy as np

from robodiag.errors import ConfigError, DataError
from robodiag.registry import component
from robodiag_spc.constants import xbar_r_constants
from robodiag_spc.vibration import centred_mean


def sliding_groups(y: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean and range of every group of `n` consecutive values along axis 1.

    `y` is (cycles, samples, ...); results are (cycles, samples − n + 1, ...), group g holding
    samples g .. g+n−1 (the window ends at sample g + n − 1).
    """
    if y.shape[1] < n:
        raise DataError(f"chart: a cycle has {y.shape[1]} samples, fewer than the group size {n}")
    csum = np.cumsum(y, axis=1)
    mean = csum[:, n - 1 :].copy()
    mean[:, 1:] -= csum[:, : y.shape[1] - n]
    mean /= n
    hi = y[:, n - 1 :].copy()
    lo = hi.copy()
    for lag in range(1, n):  # n <= 10 passes, each vectorised over all cycles and samples
        part = y[:, n - 1 - lag : y.shape[1] - lag]
        np.maximum(hi, part, out=hi)
        np.minimum(lo, part, out=lo)
    return mean, hi - lo


SIGMA_SOURCES = ("range", "cycles")


@component("chart", "xbar_r")
class XbarRChart:
    """Xbar-R chart with time-varying limits from normal reference cycles.

    At each time T every reference cycle gives one group of `n` consecutive projected values;
    X̿(T) and R̄(T) average over cycles. R limits D3·R̄ and D4·R̄. Xbar zone sigma
    (``sigma: range``, paper 001) A2·R̄/3, so the Xbar limits are X̿ ± A2·R̄; or
    (``sigma: cycles``) the spread of the reference cycles' group means about X̿(T), its variance
    averaged over `smooth` neighbouring groups, with limits X̿ ± 3 sigma.

    Args:
        n: sample group size, 2..10.
        sigma: ``range`` (within-group ranges) or ``cycles`` (between-cycle spread).
        smooth: groups over which the between-cycle variance is averaged (``sigma: cycles``).
    """

    def __init__(self, n: int = 5, sigma: str = "range", smooth: int = 25) -> None:
        self.n = n
        self.sigma = sigma
        self.smooth = smooth
        xbar_r_constants(n)  # validates n
        if sigma not in SIGMA_SOURCES:
            raise ConfigError(f"chart.sigma: '{sigma}' is not one of {', '.join(SIGMA_SOURCES)}")
        if isinstance(smooth, bool) or not isinstance(smooth, int) or smooth < 1:
            raise ConfigError(f"chart.smooth: must be an integer >= 1, got {smooth!r}")

    def fit(self, y: np.ndarray) -> XbarRChart:
        """Learn limits from projected reference values `y` (cycles, samples, components)."""
        y = np.asarray(y, dtype=np.float64)
        if y.ndim != 3:
            raise DataError(
                f"chart 'xbar_r': values must be (cycles, samples, components), got {y.shape}"
            )
        self.a2_, self.d3_, self.d4_ = xbar_r_constants(self.n)
        xbar, r = sliding_groups(y, self.n)
        self.center_ = xbar.mean(axis=0)
        self.rbar_ = r.mean(axis=0)
        if self.sigma == "range":
            self.sigma_ = self.a2_ * self.rbar_ / 3.0
        else:
            if y.shape[0] < 2:
                raise DataError("chart 'xbar_r': sigma 'cycles' needs >= 2 reference cycles")
            var = xbar.var(axis=0, ddof=1)
            self.sigma_ = np.sqrt(centred_mean(var[None], self.smooth)[0])
        self.ucl_ = self.center_ + 3.0 * self.sigma_
        self.lcl_ = self.center_ - 3.0 * self.sigma_
        self.r_ucl_ = self.d4_ * self.rbar_
        self.r_lcl_ = self.d3_ * self.rbar_
        return self

    def groups(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Xbar, R) of `y` (cycles, samples, components), each (cycles, groups, components)."""
        if not hasattr(self, "center_"):
            raise DataError("chart 'xbar_r' is not fitted; run the spc baseline first")
        xbar, r = sliding_groups(np.asarray(y, dtype=np.float64), self.n)
        if xbar.shape[1:] != self.center_.shape:
            raise DataError(
                f"chart 'xbar_r': {xbar.shape[1]} groups x {xbar.shape[2]} components, the limits "
                f"have {self.center_.shape[0]} x {self.center_.shape[1]}; same task length needed"
            )
        return xbar, r

    def beyond(self, xbar: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points outside the Xbar limits and outside the R limits (strict comparisons)."""
        return (xbar > self.ucl_) | (xbar < self.lcl_), (r > self.r_ucl_) | (r < self.r_lcl_)


def box_limit(mean: float, var: float, alpha: float) -> float:
    """Limit g·χ²_h(alpha) with g = var/(2·mean), h = 2·mean²/var (Box 1954; Nomikos 1995)."""
    from scipy.stats import chi2

    if mean <= 0 or var <= 0:
        return float(mean)
    g, h = var / (2.0 * mean), 2.0 * mean * mean / var
    return float(g * chi2.ppf(alpha, h))


class T2SpeChart:
    """Hotelling T² and SPE (Q) on the PCA model about the normal mean trajectory; contributions.

    The deviation d = x − x̄(T) of the normalised channels from their per-sample normal mean is
    split by the PCA components P into scores t = P·d and residual e = d − Pᵀt;
    T² = Σ t_k²/s_k² (s_k² the normal score variance), SPE = Σ e_j². Limits: Box's
    g·χ²_h approximation fitted to the normal values at confidence `alpha`.

    Args:
        alpha: confidence level of both limits.
    """

    def __init__(self, alpha: float = 0.999) -> None:
        self.alpha = alpha
        if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not 0.5 <= alpha < 1:
            raise ConfigError(f"t2_spe.alpha: must be in [0.5, 1), got {alpha!r}")

    def fit(self, x: np.ndarray, components: np.ndarray) -> T2SpeChart:
        """Learn mean trajectory, score variances, limits from normal `x` (cycles, samples, ch)."""
        self.mean_trajectory_ = np.asarray(x, dtype=np.float64).mean(axis=0)
        self.components_ = np.asarray(components, dtype=np.float64)
        dev = x - self.mean_trajectory_
        scores = dev @ self.components_.T
        var = scores.reshape(-1, scores.shape[-1]).var(axis=0)
        self.score_var_ = np.where(var > 0, var, 1.0)
        t2, spe = self._stats(dev, scores)
        self.t2_stats_ = np.array([t2.mean(), t2.var()])
        self.spe_stats_ = np.array([spe.mean(), spe.var()])
        self.set_alpha(self.alpha)
        return self

    def set_alpha(self, alpha: float) -> None:
        """Recompute the limits for another confidence level (no refit needed)."""
        self.alpha = alpha
        (t2_mean, t2_var), (spe_mean, spe_var) = self.t2_stats_, self.spe_stats_
        self.t2_limit_ = box_limit(float(t2_mean), float(t2_var), alpha)
        self.spe_limit_ = box_limit(float(spe_mean), float(spe_var), alpha)

    def _stats(self, dev: np.ndarray, scores: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t2 = (scores**2 / self.score_var_).sum(axis=-1)
        if self.components_.shape[0] >= self.components_.shape[1]:  # no residual space:
            return t2, np.zeros(t2.shape)  # SPE is 0, not rounding noise against a 0 limit
        resid = dev - scores @ self.components_
        return t2, np.einsum("...j,...j->...", resid, resid)

    @property
    def orthonormal(self) -> bool:
        """Whether the components are orthonormal (then the residual is never formed)."""
        p = self.components_
        return bool(np.allclose(p @ p.T, np.eye(p.shape[0]), rtol=0.0, atol=1e-10))

    def statistics(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T², SPE) per sample of `x` (cycles, samples, channels), each (cycles, samples)."""
        if not hasattr(self, "mean_trajectory_"):
            raise DataError("chart 't2_spe' is not fitted; run the spc baseline first")
        x = np.asarray(x, dtype=np.float64)
        if not self.orthonormal:
            return self._statistics_of_any(x)  # form the residual itself
        t2 = np.empty(x.shape[:2])
        spe = np.empty(x.shape[:2])
        dev = np.empty(x.shape[1:])
        scores = np.empty((x.shape[1], self.components_.shape[0]))
        for cyc in range(x.shape[0]):  # one cycle at a time: its deviations stay in cache
            np.subtract(x[cyc], self.mean_trajectory_, out=dev)
            t2[cyc], spe[cyc] = self.deviation_statistics(dev, scores)
        return t2, spe

    def deviation_statistics(self, dev: np.ndarray, scores: np.ndarray
                             ) -> tuple[np.ndarray, np.ndarray]:
        """(T², SPE) per sample of the deviations `dev` (..., samples, channels) from the mean
        trajectory; components orthonormal (:attr:`orthonormal`).

        Their scores are written into `scores` (..., samples, components). With orthonormal
        components |e|² = |d|² − |t|², without forming e.
        """
        p = self.components_
        np.matmul(dev, p.T, out=scores)
        squares = scores * scores
        t2 = (squares / self.score_var_).sum(axis=-1)
        if p.shape[0] >= p.shape[1]:  # no residual space: SPE is 0, not rounding noise
            return t2, np.zeros(t2.shape)  # against a 0 limit
        flat = dev.reshape(-1, dev.shape[-1])  # the same sums as over the leading axes, faster
        spe = np.einsum("ij,ij->i", flat, flat).reshape(dev.shape[:-1])
        spe -= squares.sum(axis=-1)
        np.maximum(spe, 0.0, out=spe)
        return t2, spe

    def _statistics_of_any(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        t2 = np.empty(x.shape[:2])
        spe = np.empty(x.shape[:2])
        for cyc in range(x.shape[0]):
            dev = x[cyc] - self.mean_trajectory_
            t2[cyc], spe[cyc] = self._stats(dev, dev @ self.components_.T)
        return t2, spe

    def contributions(self, x: np.ndarray, mask_t2: np.ndarray, mask_spe: np.ndarray) -> np.ndarray:
        """Per-channel contribution shares (cycles, channels), rows summing to 1.

        SPE contributions e_j² over the samples in `mask_spe` plus T² contributions
        Σ_k t_k·P_kj·d_j/s_k² (clipped at 0) over the samples in `mask_t2`; where a cycle has
        no masked sample, over all its samples.
        """
        dev = x - self.mean_trajectory_
        scores = dev @ self.components_.T
        resid = dev - scores @ self.components_
        c_t2 = np.clip(((scores / self.score_var_) @ self.components_) * dev, 0.0, None)
        c_spe = resid**2
        none = np.asarray(~(mask_t2.any(axis=1) | mask_spe.any(axis=1)))
        m_t2 = mask_t2 | none[:, None]
        m_spe = mask_spe | none[:, None]
        total = np.einsum("cs,csj->cj", m_t2.astype(float), c_t2) + np.einsum(
            "cs,csj->cj", m_spe.astype(float), c_spe
        )
        sums = total.sum(axis=1, keepdims=True)
        return total / np.where(sums > 0, sums, 1.0)
