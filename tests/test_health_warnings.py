"""scikit-fuzzy's numpy-2 DeprecationWarning is silenced exactly; our own warnings still surface."""

from __future__ import annotations

import warnings

import pytest
import robodiag_health.plugin  # noqa: F401
from omegaconf import OmegaConf
from robodiag_health.skfuzzy_compat import SKFUZZY_MESSAGE, quiet_skfuzzy

from robodiag.registry import create_from_config
from robodiag.testing import config_file

NUMPY_MESSAGE = (
    "Passing more than 2 positional arguments to np.maximum and np.minimum is deprecated."
)


@pytest.fixture(scope="module")
def rhi():
    return create_from_config("fuzzy", OmegaConf.load(config_file("fuzzy", "rhi_mamdani")))


def _warn_as(module: str, category: type[Warning] = DeprecationWarning,
             message: str = NUMPY_MESSAGE) -> None:
    warnings.warn_explicit(message, category, filename=f"{module}.py", lineno=1, module=module)


def test_skfuzzy_compute_warns_without_the_filter(rhi):
    """The problem is real: unfiltered, compute() emits numpy's DeprecationWarning."""
    from skfuzzy import control as ctrl

    simulation = ctrl.ControlSystemSimulation(rhi.reference_system(), cache=False)
    simulation.input["raei"], simulation.input["rti"] = 0.7, 0.4
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        simulation.compute()
    assert any(
        issubclass(w.category, DeprecationWarning) and "np.maximum" in str(w.message)
        for w in caught
    ), "scikit-fuzzy no longer warns: quiet_skfuzzy may be removed"


def test_reference_evaluate_emits_no_warning(rhi):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning at all would fail here
        value = rhi.reference_evaluate(0.7, 0.4)
    assert value == pytest.approx(rhi.evaluate(0.7, 0.4), abs=1e-3)


def test_the_filter_matches_only_skfuzzy_and_that_message():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        with quiet_skfuzzy():
            _warn_as("skfuzzy.control.controlsystem")  # silenced
            _warn_as("robodiag_health.mamdani")  # same message from our code: surfaces
            _warn_as("robodiag.registry", UserWarning, "something of ours")  # surfaces
            _warn_as("skfuzzy.control.controlsystem", UserWarning, "another skfuzzy warning")
            _warn_as("skfuzzy.control.controlsystem", DeprecationWarning, "a new deprecation")
    seen = [(w.filename, str(w.message)) for w in caught]
    assert seen == [
        ("robodiag_health.mamdani.py", NUMPY_MESSAGE),
        ("robodiag.registry.py", "something of ours"),
        ("skfuzzy.control.controlsystem.py", "another skfuzzy warning"),
        ("skfuzzy.control.controlsystem.py", "a new deprecation"),
    ]
    assert SKFUZZY_MESSAGE.startswith("Passing more than 2")


def test_our_warning_inside_the_filter_is_still_an_error_under_pytest_config(rhi):
    """pyproject makes warnings from robodiag_* modules errors; the filter must not undo that."""
    with quiet_skfuzzy(), pytest.raises(DeprecationWarning, match="np.maximum"):
        _warn_as("robodiag_health.stages")
    with quiet_skfuzzy(), pytest.raises(RuntimeWarning, match="ours"):
        _warn_as("robodiag_health.overlap", RuntimeWarning, "ours")


def test_filter_is_restored_after_the_block():
    with quiet_skfuzzy():
        pass
    with pytest.warns(DeprecationWarning, match="np.maximum"):
        _warn_as("skfuzzy.control.controlsystem")
