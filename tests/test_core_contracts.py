"""Every registered component (first-party and third-party) keeps its kind's contract, checked
as robodiag uses it: built from the composed config, against the kind's protocol, then
exercised by its kind's contract check (robodiag.testing.check_contract)."""

from __future__ import annotations

import functools

import pytest

from robodiag.testing import check_contract, components


def _installed(kind: str, name: str) -> bool:
    """Not one of the suite's own toy components (registered by other test modules, with no
    config of their own)."""
    from robodiag import registry

    return not registry.get(kind, name).obj.__module__.startswith("toy_")


COMPONENTS = [(k, n) for k, n in components() if _installed(k, n)]


@functools.cache
def checked(kind: str, name: str):
    """`check_contract` of a component as shipped, once per run (a check fits the component)."""
    return check_contract(kind, name)


def test_every_kind_with_a_contract_check_is_exercised():
    reports = [checked("classifier", name) for name in ("svm_ovo", "random_forest")]
    assert all(r.exercised and r.built_from.startswith("classifier=") for r in reports)


@pytest.mark.parametrize(("kind", "name"), COMPONENTS, ids=[f"{k}-{n}" for k, n in COMPONENTS])
def test_component_keeps_its_kinds_contract(kind, name):
    report = checked(kind, name)
    assert report.kind == kind and report.name == name


def test_a_classifier_whose_model_the_store_refuses_fails_its_contract(monkeypatch):
    """A classifier whose fitted model holds an undeclared type fails the check (with the
    store's message), and passes once it declares the types."""
    from toy_estimators import FITTED_TYPES, NearestCentroidToy

    from robodiag import registry
    from robodiag.models import ModelTypesError

    knn = registry.get("classifier", "knn").obj
    monkeypatch.setattr(knn, "pipeline", lambda self: NearestCentroidToy())
    with pytest.raises(ModelTypesError, match="toy_estimators.Centroids"):
        check_contract("classifier", "knn")
    monkeypatch.setattr(knn, "fitted_types", FITTED_TYPES, raising=False)
    assert check_contract("classifier", "knn").exercised
