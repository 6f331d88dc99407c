"""Shared fixtures: one MLflow SQLite store per test session (creating one takes seconds), and
the CLI run in the test's own process (a new ``python -m robodiag`` process costs seconds)."""

from __future__ import annotations

import os
import subprocess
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


@pytest.fixture()
def robodiag_cli(capsys: pytest.CaptureFixture, monkeypatch: pytest.MonkeyPatch, tmp_path: Path):
    """``python -m robodiag ARGS`` in this process (``robodiag.cli.main``, what the console
    entry calls): ``robodiag_cli(*args, cwd=...)`` gives a CompletedProcess with the exit code
    and what was printed. For what the CLI says and does; a test of the process itself (its
    exit, signals, ``sys.path``, output to a closed pipe) starts a real one."""

    def run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
        from robodiag.cli import main

        monkeypatch.chdir(cwd or tmp_path)
        monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
        capsys.readouterr()
        code = main(list(args))
        printed = capsys.readouterr()
        return subprocess.CompletedProcess(["robodiag", *args], code, printed.out, printed.err)

    return run


@pytest.fixture(autouse=True)
def _no_hydra_state():
    """Hydra keeps global state between in-process runs; clear it around each test."""
    from hydra.core.global_hydra import GlobalHydra

    GlobalHydra.instance().clear()
    yield
    GlobalHydra.instance().clear()
    os.environ.pop("HYDRA_FULL_ERROR", None)


def write_joint_state_bag(path: Path, stamps_ns, position, velocity=None, effort=None,
                          names=None, storage: str = "sqlite3", topic: str = "/joint_states"):
    """A ROS 2 bag (rosbags writer) of sensor_msgs/msg/JointState messages.

    `position` (and `velocity`, `effort`) are (messages, joints) arrays; `stamps_ns` the header
    stamps, also used as the bag's receive times. Returns the bag directory.
    """
    import numpy as np
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    joint_state = store.types["sensor_msgs/msg/JointState"]
    header_t = store.types["std_msgs/msg/Header"]
    time_t = store.types["builtin_interfaces/msg/Time"]
    position = np.asarray(position, dtype=np.float64)
    n, joints = position.shape
    velocity = np.zeros_like(position) if velocity is None else np.asarray(velocity, float)
    effort = np.zeros_like(position) if effort is None else np.asarray(effort, float)
    names = names or [f"joint_{j + 1}" for j in range(joints)]
    plugin = {"sqlite3": StoragePlugin.SQLITE3, "mcap": StoragePlugin.MCAP}[storage]
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        conn = writer.add_connection(topic, joint_state.__msgtype__, typestore=store)
        for i in range(n):
            ns = int(stamps_ns[i])
            msg = joint_state(
                header=header_t(stamp=time_t(sec=ns // 10**9, nanosec=ns % 10**9),
                                frame_id="base"),
                name=list(names), position=position[i], velocity=velocity[i], effort=effort[i],
            )
            writer.write(conn, ns, store.serialize_cdr(msg, joint_state.__msgtype__))
    return path


@pytest.fixture()
def joint_state_bag():
    """The `write_joint_state_bag` helper, as a fixture."""
    return write_joint_state_bag


@pytest.fixture()
def voraus_parquet() -> Path:
    """The voraus-AD excerpt in ../shared/data/ (not shipped: CC BY-NC-SA 4.0), or a skip."""
    path = SHARED_DATA / "voraus_ad_excerpt" / "test.parquet"
    if not path.exists():
        pytest.skip(f"voraus-AD excerpt not found at {path} (CC BY-NC-SA 4.0: not shipped with "
                    "robodiag; put it in ../shared/data/ to run this test)")
    return path
