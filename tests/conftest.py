"""Shared fixtures: one MLflow SQLite store per test session (creating one takes seconds)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
SHARED_DATA = TESTS.parent.parent / "shared" / "data"


@pytest.fixture(scope="session")
def store_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A session-wide tracking store directory, created and migrated once."""
    path = tmp_path_factory.mktemp("store")
    from robodiag.tracking import prepare_store

    prepare_store({"backend": "sqlite", "path": str(path / "mlflow.db"),
                   "artifacts": str(path / "mlartifacts")})
    return path


@pytest.fixture()
def tracking_args(store_dir: Path) -> list[str]:
    return [f"tracking.path={store_dir / 'mlflow.db'}",
            f"tracking.artifacts={store_dir / 'mlartifacts'}"]


@pytest.fixture()
def run_dir_args(tmp_path: Path) -> list[str]:
    return [f"hydra.run.dir={tmp_path / 'run'}", "quiet=true"]


@pytest.fixture(autouse=True)
def _no_hydra_state():
    """Hydra keeps global state between in-process runs; clear it around each test."""
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()
    os.environ.pop("HYDRA_FULL_ERROR", None)
