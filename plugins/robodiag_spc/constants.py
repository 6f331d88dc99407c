"""Xbar-R chart constants A2, D3, D4 computed from the distribution of the normal range.

d2(n) = E[W] and d3(n) = sd(W) of the range W of n standard normal values are integrated
numerically (Tippett's formulas); then A2 = 3 / (d2·sqrt(n)), D3 = max(0, 1 − 3·d3/d2),
D4 = 1 + 3·d3/d2. Results match the published table (A2 1.880…0.308) to 1e-3.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from robodiag.errors import ConfigError

MIN_GROUP, MAX_GROUP = 2, 10


@cache
def range_moments(n: int) -> tuple[float, float]:
    """(d2, d3): mean and standard deviation of the range of `n` standard normal values."""
    from scipy.special import ndtr

    x = np.linspace(-8.0, 8.0, 1201)
    h = x[1] - x[0]
    cdf = ndtr(x)
    d2 = float(np.sum(1.0 - cdf**n - (1.0 - cdf) ** n) * h)
    # E[W^2] = 2 ∫∫_{x<y} 1 − F(y)^n − (1 − F(x))^n + (F(y) − F(x))^n dx dy
    fx, fy = cdf[:, None], cdf[None, :]
    integrand = 1.0 - fy**n - (1.0 - fx) ** n + np.clip(fy - fx, 0.0, None) ** n
    upper = np.triu(integrand, k=1) + 0.5 * np.diag(np.diag(integrand))
    ew2 = 2.0 * float(upper.sum()) * h * h
    return d2, float(np.sqrt(max(ew2 - d2 * d2, 0.0)))


def xbar_r_constants(n: int) -> tuple[float, float, float]:
    """(A2, D3, D4) for sample groups of `n` values, n = 2..10."""
    if isinstance(n, bool) or not isinstance(n, int) or not MIN_GROUP <= n <= MAX_GROUP:
        raise ConfigError(
            f"chart.n: sample group size must be an integer {MIN_GROUP}..{MAX_GROUP}, got {n!r}"
        )
    d2, d3 = range_moments(n)
    return 3.0 / (d2 * np.sqrt(n)), max(0.0, 1.0 - 3.0 * d3 / d2), 1.0 + 3.0 * d3 / d2
