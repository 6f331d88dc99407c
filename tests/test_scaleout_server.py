"""``tracking=server``: the URI from a local file written once, an MLflow server on
PostgreSQL with served artifacts, and a wrong database login in one line without the password."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from robodiag.errors import BadInput, ConfigError
from robodiag.tracking import store_uri
from robodiag.tracking_server import check_database, server_uri

SECRET = "s3cret-Pw-0815"


def uri_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "tracking.yaml"
    path.write_text(text)
    return path


def test_the_server_uri_comes_from_the_local_file(tmp_path):
    path = uri_file(tmp_path, "uri: http://mlflow.plant:5000\n")
    cfg = {"backend": "server", "uri": None, "uri_file": str(path)}
    assert store_uri(cfg) == ("http://mlflow.plant:5000", None)
    # an explicit tracking.uri still wins
    assert store_uri({**cfg, "uri": "http://other:5001"})[0] == "http://other:5001"


def test_without_uri_or_file_the_line_says_where_to_write_it(tmp_path):
    missing = tmp_path / "nowhere" / "tracking.yaml"
    with pytest.raises(ConfigError) as caught:
        store_uri({"backend": "server", "uri": None, "uri_file": str(missing)})
    assert str(missing) in str(caught.value) and "tracking.uri" in str(caught.value)


@pytest.mark.parametrize("text", [
    f"uri: http://x:5000\npassword: {SECRET}\n",   # an extra key
    f"- {SECRET}\n",                                # not a mapping
    f"uri: [{SECRET}\n",                            # not YAML
])
def test_a_bad_local_file_is_one_line_without_its_text(tmp_path, text):
    path = uri_file(tmp_path, text)
    with pytest.raises(ConfigError) as caught:
        server_uri({"uri": None, "uri_file": str(path)})
    assert str(path) in str(caught.value) and SECRET not in str(caught.value)


def test_a_database_password_leaves_the_uri_before_mlflow_sees_it(tmp_path, monkeypatch):
    monkeypatch.delenv("PGPASSWORD", raising=False)
    path = uri_file(tmp_path, f"uri: postgresql://plant:{SECRET}@db.plant:5433/mlflow\n")
    uri, artifacts = server_uri({"uri": None, "uri_file": str(path),
                                 "artifacts": str(tmp_path / "art")})
    assert uri == "postgresql+psycopg://plant@db.plant:5433/mlflow"
    assert os.environ["PGPASSWORD"] == SECRET
    assert artifacts == (tmp_path / "art").resolve().as_uri()


def test_a_password_in_the_config_is_refused_since_runs_record_their_config(tmp_path):
    with pytest.raises(ConfigError) as caught:
        server_uri({"uri": f"postgresql://plant:{SECRET}@db:5432/mlflow",
                    "uri_file": str(tmp_path / "t.yaml")})
    assert SECRET not in str(caught.value) and "~/.pgpass" in str(caught.value)


def test_a_database_nobody_listens_on_is_one_line(monkeypatch):
    pytest.importorskip("psycopg")
    from mlflow_server_support import free_port

    monkeypatch.setenv("PGPASSWORD", SECRET)
    uri = f"postgresql+psycopg://plant@127.0.0.1:{free_port()}/mlflow"
    with pytest.raises(BadInput) as caught:
        check_database(uri, timeout_s=2)
    line = str(caught.value)
    assert line.startswith(f"tracking database {uri} ") and "cannot be reached" in line
    assert SECRET not in line and "\n" not in line


def robodiag(*args: str, cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    clean = {k: v for k, v in os.environ.items() if k not in ("HYDRA_FULL_ERROR", "PGPASSWORD")}
    return subprocess.run([sys.executable, "-m", "robodiag", *args], cwd=cwd,
                          env={**clean, **(env or {})}, capture_output=True, text=True,
                          timeout=900)


def files_holding(root: Path, secret: str) -> list[str]:
    """Files under `root` whose bytes hold `secret`."""
    return [str(p) for p in root.rglob("*") if p.is_file() and secret.encode() in p.read_bytes()]


@pytest.mark.slow
def test_wrong_database_credentials_are_one_line_and_the_password_is_nowhere(tmp_path):
    from postgres_support import postgres_server

    with postgres_server() as pg:
        work = tmp_path / "work"
        work.mkdir()
        wrong = "Wr0ng-" + SECRET
        path = uri_file(tmp_path, f"uri: {pg.uri(password=wrong)}\n")
        proc = robodiag("+robot=beagle2", "+stage=detect", "tracking=server",
                        f"tracking.uri_file={path}", f"tracking.artifacts={work / 'art'}",
                        cwd=work)
        err = proc.stderr.strip()
        assert proc.returncode == 2, err
        assert len(err.splitlines()) == 1 and "Traceback" not in err, err
        assert "refused the login" in err and f"127.0.0.1:{pg.port}/mlflow" in err
        assert wrong not in proc.stdout + proc.stderr
        assert files_holding(work, wrong) == []
        # the right password in the same file: the same command runs
        path.write_text(f"uri: {pg.uri()}\n")
        proc = robodiag("+robot=beagle2", "+stage=detect", "tracking=server",
                        f"tracking.uri_file={path}", f"tracking.artifacts={work / 'art'}",
                        "quiet=true", cwd=work)
        assert proc.returncode == 0, proc.stderr[-2000:]
        assert files_holding(work, pg.password) == []


@pytest.mark.slow
def test_a_tracked_run_on_an_mlflow_server_on_postgres(tmp_path):
    """The URI from the local file only; the run, its stage runs and its artifacts land in
    the server (artifacts served by it, not written by the client)."""
    from mlflow.tracking import MlflowClient
    from postgres_support import mlflow_on_postgres, postgres_server

    with postgres_server() as pg, mlflow_on_postgres(pg, tmp_path / "served") as url:
        path = uri_file(tmp_path, f"uri: {url}\n")
        work = tmp_path / "work"
        work.mkdir()
        proc = robodiag("+robot=beagle2", "+stage=detect", "tracking=server",
                        f"tracking.uri_file={path}", "quiet=true", cwd=work)
        assert proc.returncode == 0, proc.stderr[-2000:]
        client = MlflowClient(tracking_uri=url)
        exp = client.get_experiment_by_name("robodiag")
        runs = client.search_runs([exp.experiment_id])
        assert runs and all(r.info.status == "FINISHED" for r in runs)
        assert all(r.info.artifact_uri.startswith("mlflow-artifacts:") for r in runs)
        served = [p for p in (tmp_path / "served").rglob("*") if p.is_file()]
        assert served, "no artifact reached the server's artifact store"
        assert not (work / "mlruns").exists() and not (work / "outputs" / "mlflow.db").exists()
