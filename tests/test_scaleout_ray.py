"""Sweeps on Ray (``-m hydra/launcher=ray``): judged like every sweep, refused in one line
when a setting could run code or the Ray head does not answer, and run on a local Ray."""

from __future__ import annotations

import contextlib
import json
import os
import socket
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from robodiag import launcher_ray
from robodiag.errors import BadInput, ConfigError

RAY = launcher_ray.RAY_LAUNCHER


def ray_node(init: dict | None = None, remote: dict | None = None) -> dict:
    return {"_target_": RAY, "ray": {"init": {"address": None, **(init or {})},
                                     "remote": remote or {}}}


@pytest.mark.parametrize(("init", "remote", "fragment"), [
    ({"runtime_env": {"env_vars": {"LD_PRELOAD": "/x.so"}}}, None, "ray.init.runtime_env"),
    ({"_system_config": {"a": 1}}, None, "ray.init._system_config"),
    (None, {"runtime_env": {"pip": ["evil"]}}, "ray.remote.runtime_env"),
    ({"num_cpus": "2"}, None, "takes int"),
    ({"num_cpus": True}, None, "takes int"),
    ({"num_cpus": -1}, None, "must not be negative"),
    ({"address": "file:///etc/passwd"}, None, "host:port"),
])
def test_ray_settings_that_could_run_code_or_are_wrong_are_refused(init, remote, fragment):
    with pytest.raises(ConfigError, match=fragment.replace(".", r"\.")):
        launcher_ray.check_settings(ray_node(init, remote))


def test_plain_ray_resources_are_accepted():
    launcher_ray.check_settings(ray_node({"num_cpus": 2, "include_dashboard": False,
                                          "address": "10.0.0.5:6379"},
                                         {"num_cpus": 1, "max_retries": 0}))
    launcher_ray.check_settings({"_target_": "another.Launcher", "ray": {"init": {"x": 1}}})


@contextlib.contextmanager
def silent_server() -> Iterator[int]:
    """A TCP port that accepts connections and never says a word (a wrong or hung host)."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen(8)
    held: list[socket.socket] = []
    stop = threading.Event()

    def accept() -> None:
        server.settimeout(0.1)
        while not stop.is_set():
            with contextlib.suppress(OSError):
                held.append(server.accept()[0])

    thread = threading.Thread(target=accept, daemon=True)
    thread.start()
    try:
        yield server.getsockname()[1]
    finally:
        stop.set()
        thread.join()
        for conn in held:
            conn.close()
        server.close()


def test_a_ray_head_that_does_not_answer_is_refused_with_the_timeout():
    with silent_server() as port, pytest.raises(BadInput) as caught:
        launcher_ray.check_head_answers(ray_node({"address": f"127.0.0.1:{port}"}),
                                        launcher_ray.RayHeadCheck(timeout_s=0.5))
    line = str(caught.value)
    assert f"127.0.0.1:{port}" in line and "does not answer within 0.5 s" in line
    assert "ray start --head" in line and "\n" not in line


def test_a_local_ray_needs_no_head(monkeypatch):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    launcher_ray.check_head_answers(ray_node(), launcher_ray.RayHeadCheck(timeout_s=0.01))


def test_without_an_address_ray_address_is_checked(monkeypatch):
    with silent_server() as port, pytest.raises(BadInput, match=r"\(RAY_ADDRESS\)"):
        monkeypatch.setenv("RAY_ADDRESS", f"127.0.0.1:{port}")
        launcher_ray.check_head_answers(ray_node(), launcher_ray.RayHeadCheck(timeout_s=0.3))


def test_a_sweep_to_a_silent_ray_address_stops_before_any_job(tmp_path, capsys, monkeypatch):
    """Through the whole CLI: one line, exit 2, the timeout named, no sweep dir made."""
    pytest.importorskip("hydra_plugins.hydra_ray_launcher")
    from robodiag import cli

    monkeypatch.setenv("ROBODIAG_RAY_TIMEOUT_S", "0.5")
    sweep_dir = tmp_path / "sweep"
    with silent_server() as port:
        code = cli.main(["-m", "hydra/launcher=ray",
                         f"+hydra.launcher.ray.init.address=127.0.0.1:{port}",
                         "+stage=plugins", "tracking=none", "quiet=true,false",
                         f"hydra.sweep.dir={sweep_dir}"])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "does not answer within 0.5 s" in err
    assert not sweep_dir.exists()


def test_a_ray_runtime_env_on_the_command_line_is_refused(tmp_path, capsys):
    pytest.importorskip("hydra_plugins.hydra_ray_launcher")
    from robodiag import cli

    code = cli.main(["-m", "hydra/launcher=ray",
                     "+hydra.launcher.ray.init.runtime_env.env_vars.LD_PRELOAD=/tmp/x.so",
                     "+stage=plugins", "tracking=none", "quiet=true,false",
                     f"hydra.sweep.dir={tmp_path / 'sweep'}"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "ray.init.runtime_env" in err and "refused" in err, err


def ray_sweep(values: list[int], workers: int, sweep_dir: Path, tracking: list[str],
              cwd: Path, robot: list[str]) -> subprocess.CompletedProcess:
    """A detect sweep over ``acquire.seed`` on a new local Ray cluster of `workers` CPUs
    (``address=local``: never one that another process started on this machine)."""
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    env["RAY_USAGE_STATS_ENABLED"] = "0"
    # Ray runs its workers at nice 15 (made for dedicated nodes); on a shared test machine
    # that measures the other users' load instead of the sweep
    env.setdefault("RAY_worker_niceness", "0")
    return subprocess.run(
        [sys.executable, "-m", "robodiag", "-m", "hydra/launcher=ray",
         "+hydra.launcher.ray.init.address=local", f"+hydra.launcher.ray.init.num_cpus={workers}",
         "+hydra.launcher.ray.init.include_dashboard=false", *robot, "+stage=detect",
         f"acquire.seed={','.join(str(v) for v in values)}", *tracking, "quiet=true",
         f"hydra.sweep.dir={sweep_dir}"],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=1800)


def finished_jobs(sweep_dir: Path) -> dict[int, dict]:
    """Each job's summary.json (``robodiag.run``'s result), by job number."""
    jobs = {}
    for path in sweep_dir.glob("*/summary.json"):
        if path.parent.name.isdigit():
            jobs[int(path.parent.name)] = json.loads(path.read_text())
    return jobs


@pytest.mark.slow
def test_two_jobs_on_a_local_ray_cluster_run_their_judged_configs(tmp_path):
    """A 2-job sweep on a Ray cluster the launcher starts: both jobs finish, each with the
    config the gate judged (its own seed), both runs in one tracking store."""
    pytest.importorskip("hydra_plugins.hydra_ray_launcher")
    store = tmp_path / "store"
    proc = ray_sweep([11, 12], 2, tmp_path / "sweep",
                     [f"tracking.path={store / 'mlflow.db'}",
                      f"tracking.artifacts={store / 'art'}"], tmp_path, ["+robot=beagle2"])
    if proc.returncode != 0 and "ray" in proc.stderr.lower() and "Traceback" in proc.stderr and (
            "robodiag" not in proc.stderr.splitlines()[-1]):
        pytest.skip(f"Ray could not start here: {proc.stderr.strip().splitlines()[-1][:200]}")
    assert proc.returncode == 0, proc.stderr[-3000:]
    jobs = finished_jobs(tmp_path / "sweep")
    assert sorted(jobs) == [0, 1]
    assert all(j["status"] == "finished" for j in jobs.values())
    for num, seed in ((0, 11), (1, 12)):
        resolved = (tmp_path / "sweep" / str(num) / "resolved_config.yaml").read_text()
        assert f"seed: {seed}" in resolved
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{store / 'mlflow.db'}")
    exp = client.get_experiment_by_name("robodiag")
    parents = client.search_runs([exp.experiment_id], "tags.`robodiag.kind` = 'pipeline'")
    assert sorted(r.info.status for r in parents) == ["FINISHED", "FINISHED"]
