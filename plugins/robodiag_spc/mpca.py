"""Multiway PCA batch-level monitoring (Nomikos & MacGregor 1994/1995): one cycle, one point.

Every cycle of normalised channels (samples x channels) is averaged over `blocks` blocks of
consecutive samples and unfolded batch-wise into one row of blocks x channels values. Each
column is centred and scaled over the reference cycles (the mean trajectory and its
between-cycle spread), and PCA of the reference rows gives the batch model. A new cycle gets
Hotelling T² = Σ_a t_a²/λ_a on the kept components with the F limit for a new observation,
A(I²−1)/(I(I−A))·F_α(A, I−A), and SPE = Σ e² of its residual with Box's g·χ²_h limit, g and h
matched to the SPE of every reference cycle left out of its own model (in-sample residuals of
a model fitted on I cycles in a space of blocks x channels dimensions are too small by about
(I−1−A)/(I−1)). Components, confidences and limits can change without refitting: the full
decomposition and the leave-one-out SPE for every component count are kept.
"""

from __future__ import annotations

import numpy as np

from robodiag.errors import ConfigError, DataError

MIN_REFERENCE = 3


def check_share(key: str, value: object, lo: float, hi: float, closed_hi: bool) -> None:
    ok = not isinstance(value, bool) and isinstance(value, (int, float)) and (
        lo < value <= hi if closed_hi else lo <= value < hi
    )
    if not ok:
        span = f"({lo}, {hi}]" if closed_hi else f"[{lo}, {hi})"
        raise ConfigError(f"{key}: must be in {span}, got {value!r}")


def block_means(x: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Means of `x` (cycles, samples, channels) over sample blocks [edges[b], edges[b+1]).

    One ``np.add.reduceat`` along the samples (on a chunk of a few cycles in cache it is as
    fast as summing a gathered (cycles, blocks, L, channels) copy).
    """
    x = np.asarray(x, dtype=np.float64)
    return np.add.reduceat(x, edges[:-1], axis=1) / np.diff(edges)[None, :, None]


def f_limit(n_components: int, n_reference: int, alpha: float) -> float:
    """T² limit of a new batch: A(I²−1)/(I(I−A))·F_alpha(A, I−A) (Nomikos & MacGregor 1995)."""
    from scipy.stats import f

    a, i = n_components, n_reference
    return float(a * (i * i - 1) / (i * (i - a)) * f.ppf(alpha, a, i - a))


#: Sample blocks per cycle (cycles shorter than this use one block per sample).
DEFAULT_BLOCKS = 100


class MpcaChart:
    """Batch-level T² and SPE of whole cycles on a multiway PCA model of the reference cycles.

    Args:
        blocks: sample blocks per cycle (each averaged), so a cycle is blocks x channels values.
        explained_variance: keep the fewest batch components explaining this share of the
            reference variance (at most reference cycles − 2).
        alpha_t2: confidence of the T² (F) limit.
        alpha_spe: confidence of the SPE (Box χ²) limit.
    """

    def __init__(self, blocks: int = DEFAULT_BLOCKS, explained_variance: float = 0.9,
                 alpha_t2: float = 0.999, alpha_spe: float = 0.999) -> None:
        self.blocks = blocks
        if isinstance(blocks, bool) or not isinstance(blocks, int) or blocks < 1:
            raise ConfigError(f"mpca.blocks: must be an integer >= 1, got {blocks!r}")
        self.set_limits(explained_variance, alpha_t2, alpha_spe)

    # ------------------------------------------------------------------ fit
    def fit(self, x: np.ndarray) -> MpcaChart:
        """Learn the batch model from normalised reference cycles `x` (cycles, samples, ch)."""
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 3:
            raise DataError(
                f"chart 'mpca': cycles must be (cycles, samples, channels), got {x.shape}"
            )
        n_ref, n_samples, n_ch = x.shape
        if n_ref < MIN_REFERENCE:
            raise DataError(
                f"chart 'mpca': {n_ref} reference cycle(s); batch-level limits need at least "
                f"{MIN_REFERENCE} normal cycles (30 recommended)"
            )
        if self.blocks > n_samples:
            raise ConfigError(
                f"mpca.blocks: {self.blocks} blocks for cycles of {n_samples} samples; use "
                f"at most {n_samples}"
            )
        self.edges_ = np.linspace(0, n_samples, self.blocks + 1).round().astype(np.int64)
        self.n_channels_ = n_ch
        rows = block_means(x, self.edges_).reshape(n_ref, -1)
        self.mean_ = rows.mean(axis=0)
        self.scale_ = self._scale(rows.std(axis=0, ddof=1))
        scaled = (rows - self.mean_) / self.scale_
        _, sing, vt = np.linalg.svd(scaled, full_matrices=False)
        rank = n_ref - 1  # centred rows span at most I−1 directions
        vt = vt[:rank]
        signs = np.sign(vt[np.arange(rank), np.abs(vt).argmax(axis=1)])
        self.loadings_ = vt * np.where(signs == 0, 1.0, signs)[:, None]
        self.eigenvalues_ = sing[:rank] ** 2 / (n_ref - 1)
        self.loo_spe_ = self._leave_one_out_spe(rows)
        self.n_reference_ = n_ref
        self.set_limits(self.explained_variance, self.alpha_t2, self.alpha_spe)
        return self

    @staticmethod
    def _scale(std: np.ndarray) -> np.ndarray:
        tiny = 1e-9 * max(float(np.max(std, initial=0.0)), 1e-300)
        return np.where(std > tiny, std, 1.0)

    def _leave_one_out_spe(self, rows: np.ndarray) -> np.ndarray:
        """SPE of each reference cycle on a model of the others, for A = 1..I−2: (I, I−2)."""
        n = rows.shape[0]
        others = np.ones((n, n), dtype=bool)
        np.fill_diagonal(others, False)
        rest = np.broadcast_to(rows, (n,) + rows.shape)[others].reshape(n, n - 1, -1)
        mean = rest.mean(axis=1)
        scale = np.stack([self._scale(s) for s in rest.std(axis=1, ddof=1)])
        scaled_rest = (rest - mean[:, None]) / scale[:, None]
        left_out = (rows - mean) / scale  # (I, M)
        _, _, vt = np.linalg.svd(scaled_rest, full_matrices=False)  # (I, I−1, M)
        scores = np.einsum("ikm,im->ik", vt[:, : n - 2], left_out)
        total = (left_out**2).sum(axis=1)
        return np.clip(total[:, None] - np.cumsum(scores**2, axis=1), 0.0, None)

    # ------------------------------------------------------------------ limits
    def set_limits(self, explained_variance: float, alpha_t2: float, alpha_spe: float) -> None:
        """Choose the components and recompute both limits (no refit needed)."""
        check_share("mpca.explained_variance", explained_variance, 0.0, 1.0, True)
        check_share("mpca.alpha_t2", alpha_t2, 0.5, 1.0, False)
        check_share("mpca.alpha_spe", alpha_spe, 0.5, 1.0, False)
        self.explained_variance = explained_variance
        self.alpha_t2 = alpha_t2
        self.alpha_spe = alpha_spe
        if not hasattr(self, "eigenvalues_"):
            return
        from robodiag_spc.charts import box_limit

        n_ref = int(self.n_reference_)
        total = float(self.eigenvalues_.sum())
        ratio = self.eigenvalues_ / total if total > 0 else np.full(self.eigenvalues_.size, 0.0)
        k = int(np.searchsorted(np.cumsum(ratio), explained_variance - 1e-12) + 1)
        self.n_components_ = max(1, min(k, n_ref - 2))
        self.explained_variance_ratio_ = float(ratio[: self.n_components_].sum())
        self.t2_limit_ = f_limit(self.n_components_, n_ref, alpha_t2)
        spe = self.loo_spe_[:, self.n_components_ - 1]
        self.spe_limit_ = box_limit(float(spe.mean()), float(spe.var(ddof=1)), alpha_spe)
        log_spe = np.log(np.maximum(spe, 1e-300))
        self.log_spe_mean_ = float(log_spe.mean())
        self.log_spe_sd_ = float(log_spe.std(ddof=1)) or 1.0

    def spe_scores(self, spe: np.ndarray) -> np.ndarray:
        """Batch SPE standardised on the log scale of the reference's leave-one-out SPE."""
        log_spe = np.log(np.maximum(np.asarray(spe, dtype=np.float64), 1e-300))
        return (log_spe - self.log_spe_mean_) / self.log_spe_sd_

    # ------------------------------------------------------------------ monitor
    def rows(self, x: np.ndarray) -> np.ndarray:
        """Unfolded, centred and scaled batch rows (cycles, blocks x channels) of `x`.

        `statistics_of` and `contributions_of` take them, so that a caller needing both reads
        the cycles once.
        """
        return self._scaled_rows(x)

    def _scaled_rows(self, x: np.ndarray) -> np.ndarray:
        if not hasattr(self, "loadings_"):
            raise DataError("chart 'mpca' is not fitted; run the spc baseline first")
        x = np.asarray(x, dtype=np.float64)
        if x.ndim != 3 or x.shape[1] != self.edges_[-1] or x.shape[2] != self.n_channels_:
            raise DataError(
                f"chart 'mpca': cycles of shape {x.shape[1:]}, the batch model was fitted on "
                f"({int(self.edges_[-1])}, {int(self.n_channels_)}); same task and channels needed"
            )
        return (block_means(x, self.edges_).reshape(x.shape[0], -1) - self.mean_) / self.scale_

    def _parts(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p = self.loadings_[: self.n_components_]
        scores = rows @ p.T
        return scores, rows - scores @ p, self.eigenvalues_[: self.n_components_]

    def statistics(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T², SPE) of every cycle of `x` (cycles, samples, channels), each (cycles,)."""
        return self.statistics_of(self._scaled_rows(x))

    def statistics_of(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(T², SPE) of batch `rows` (see `rows`), each (cycles,)."""
        return self._statistics(self._parts(rows))

    @staticmethod
    def _statistics(parts: tuple[np.ndarray, np.ndarray, np.ndarray]
                    ) -> tuple[np.ndarray, np.ndarray]:
        scores, resid, lam = parts
        return (scores**2 / lam).sum(axis=1), (resid**2).sum(axis=1)

    def judged_of(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(T², SPE, contributions) of batch `rows`, each cycle's contributions chosen by its
        own alarms on the limits (`contributions_of`); the rows projected once for all three."""
        parts = self._parts(rows)
        t2, spe = self._statistics(parts)
        return t2, spe, self._contributions(rows, parts, t2 > self.t2_limit_,
                                            spe > self.spe_limit_)

    def contributions(self, x: np.ndarray, t2_alarm: np.ndarray,
                      spe_alarm: np.ndarray) -> np.ndarray:
        """Per-channel contribution shares (cycles, channels), rows summing to 1.

        SPE: the squared residuals summed over a channel's blocks; T²: Σ_a t_a·P_aj·x_j/λ_a
        summed over its blocks (clipped at 0). A cycle alarmed on SPE (or not at all) takes its
        SPE shares, one alarmed on T² only its T² shares, one alarmed on both their mean.
        """
        return self.contributions_of(self._scaled_rows(x), t2_alarm, spe_alarm)

    def contributions_of(self, rows: np.ndarray, t2_alarm: np.ndarray,
                         spe_alarm: np.ndarray) -> np.ndarray:
        """`contributions` of batch `rows` (see `rows`)."""
        return self._contributions(rows, self._parts(rows), t2_alarm, spe_alarm)

    def _contributions(self, rows: np.ndarray, parts: tuple[np.ndarray, np.ndarray, np.ndarray],
                       t2_alarm: np.ndarray, spe_alarm: np.ndarray) -> np.ndarray:
        scores, resid, lam = parts
        n_cyc = rows.shape[0]
        c_spe = (resid**2).reshape(n_cyc, -1, self.n_channels_).sum(axis=1)
        c_t2 = np.clip((((scores / lam) @ self.loadings_[: self.n_components_]) * rows)
                       .reshape(n_cyc, -1, self.n_channels_).sum(axis=1), 0.0, None)

        def shares(c: np.ndarray) -> np.ndarray:
            s = c.sum(axis=1, keepdims=True)
            return c / np.where(s > 0, s, 1.0)

        s_spe, s_t2 = shares(c_spe), shares(c_t2)
        t2_only = (t2_alarm & ~spe_alarm)[:, None]
        both = (t2_alarm & spe_alarm)[:, None]
        return np.where(t2_only, s_t2, np.where(both, 0.5 * (s_t2 + s_spe), s_spe))
