"""PCA projection of the normalised channels (paper 001 §3.1.2)."""

from __future__ import annotations

import numpy as np

from robodiag.errors import ConfigError, DataError
from robodiag.registry import component


@component("projection", "pca")
class PcaProjection:
    """Principal components of normal data: 1-2 components, or as many as explain a variance share.

    Args:
        n_components: number of components kept (ignored when `explained_variance` is set).
        explained_variance: keep the fewest components whose cumulative explained variance
            ratio reaches this share (0 < share <= 1).
    """

    def __init__(self, n_components: int = 1, explained_variance: float | None = None) -> None:
        self.n_components = n_components
        self.explained_variance = explained_variance
        if isinstance(n_components, bool) or not isinstance(n_components, int) or n_components < 1:
            raise ConfigError(
                f"projection.n_components: must be an integer >= 1, got {n_components!r}"
            )
        if explained_variance is not None and not 0.0 < explained_variance <= 1.0:
            raise ConfigError(
                f"projection.explained_variance: must be in (0, 1], got {explained_variance!r}"
            )

    def fit(self, x: np.ndarray) -> PcaProjection:
        """Eigen-decompose the covariance of `x` (..., channels); every leading axis is samples."""
        flat = np.asarray(x, dtype=np.float64).reshape(-1, np.shape(x)[-1])
        m = flat.shape[1]
        if flat.shape[0] < 2:
            raise DataError("projection 'pca': needs at least 2 samples to fit")
        self.mean_ = flat.mean(axis=0)
        centred = flat - self.mean_
        cov = centred.T @ centred / flat.shape[0]
        eigval, eigvec = np.linalg.eigh(cov)
        order = np.argsort(eigval)[::-1]
        eigval = np.clip(eigval[order], 0.0, None)
        eigvec = eigvec[:, order].T
        # deterministic sign: the largest-magnitude loading of each component is positive
        signs = np.sign(eigvec[np.arange(m), np.abs(eigvec).argmax(axis=1)])
        eigvec *= np.where(signs == 0, 1.0, signs)[:, None]
        total = float(eigval.sum())
        ratio = eigval / total if total > 0 else np.full(m, 1.0 / m)
        if self.explained_variance is not None:
            k = int(np.searchsorted(np.cumsum(ratio), self.explained_variance - 1e-12) + 1)
        else:
            k = self.n_components
        if k > m:
            raise ConfigError(
                f"projection.n_components: {k} components asked for, the data has {m} channels"
            )
        self.eigenvalues_ = eigval
        self.all_components_ = eigvec
        self.components_ = eigvec[:k]
        self.explained_variance_ = eigval[:k]
        self.explained_variance_ratio_ = ratio[:k]
        self.n_components_ = k
        return self

    def transform(self, x: np.ndarray) -> np.ndarray:
        """Scores of `x` (..., channels) on the kept components, shape (..., n_components_)."""
        if not hasattr(self, "components_"):
            raise DataError("projection 'pca' is not fitted; run the spc baseline first")
        scores = np.asarray(x, dtype=np.float64) @ self.components_.T  # no centred copy of x
        scores -= self.mean_ @ self.components_.T
        return scores
