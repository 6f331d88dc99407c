"""Calling scikit-fuzzy 0.5 under numpy 2.x without hiding robodiag's own warnings.

scikit-fuzzy 0.5 calls ``np.maximum(a, b, out)`` with a third positional argument inside
``ControlSystemSimulation.compute()``; numpy >= 2.4 warns about that with a DeprecationWarning
attributed to ``skfuzzy.control.controlsystem``. The filter below matches exactly that category,
module and message, so every other warning (ours above all) still surfaces.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator

SKFUZZY_MODULE = r"skfuzzy(\..*)?$"
SKFUZZY_MESSAGE = r"Passing more than 2 positional arguments to np\.maximum and np\.minimum"


@contextlib.contextmanager
def quiet_skfuzzy() -> Iterator[None]:
    """Suppress scikit-fuzzy's known numpy-2 DeprecationWarning, and nothing else."""
    with warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore",
            message=SKFUZZY_MESSAGE,
            category=DeprecationWarning,
            module=SKFUZZY_MODULE,
        )
        yield
