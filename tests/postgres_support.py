"""Test support: a throw-away PostgreSQL server on a free loopback port (initdb in a temporary
folder, pg_ctl), and an MLflow tracking server on it; skipped with the reason where they
cannot start."""

from __future__ import annotations

import contextlib
import glob
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from mlflow_server_support import free_port, server_env

USER = "robodiag"
DATABASE = "mlflow"


@dataclass(frozen=True)
class Postgres:
    """A running PostgreSQL: its port and the login robodiag's tests use."""

    port: int
    password: str

    def uri(self, password: str | None = None) -> str:
        secret = self.password if password is None else password
        return f"postgresql://{USER}:{secret}@127.0.0.1:{self.port}/{DATABASE}"


def _bindir() -> Path | None:
    found = shutil.which("pg_ctl")
    if found:
        return Path(os.path.realpath(found)).parent
    versions = sorted(glob.glob("/usr/lib/postgresql/*/bin/pg_ctl"))
    return Path(versions[-1]).parent if versions else None


def _as_owner(command: list[str]) -> list[str]:
    """PostgreSQL refuses to run as root: run its tools as the postgres user then."""
    if os.geteuid() != 0:
        return command
    runuser = shutil.which("runuser")
    return [runuser, "-u", "postgres", "--", *command] if runuser else [
        "su", "postgres", "-s", "/bin/sh", "-c", " ".join(command)]


@contextlib.contextmanager
def postgres_server(password: str = "right-pw-4711") -> Iterator[Postgres]:
    """PostgreSQL with user ``robodiag`` (password login) and database ``mlflow``; stopped
    and removed on exit. Skips the test when PostgreSQL is not installed or cannot start."""
    bindir = _bindir()
    if bindir is None:
        pytest.skip("PostgreSQL is not installed (apt-get install postgresql)")
    pytest.importorskip("psycopg", reason="psycopg is not installed (pip install "
                                          "'robodiag[scale]')")
    root = Path(tempfile.mkdtemp(prefix="robodiag-pg-"))
    data, pwfile = root / "data", root / "pw"
    pwfile.write_text(password)
    if os.geteuid() == 0:
        shutil.chown(root, "postgres")
        shutil.chown(pwfile, "postgres")
    os.chmod(pwfile, 0o600)
    port = free_port()
    started = False
    try:
        init = subprocess.run(_as_owner([str(bindir / "initdb"), "-D", str(data), "-U", USER,
                                         f"--pwfile={pwfile}", "-A", "scram-sha-256", "-E",
                                         "UTF8", "--no-sync"]),
                              capture_output=True, text=True, timeout=120)
        if init.returncode != 0:
            pytest.skip(f"initdb failed: {init.stderr.strip()[-200:]}")
        options = f"-p {port} -k {root} -c listen_addresses=127.0.0.1 -c fsync=off"
        start = subprocess.run(_as_owner([str(bindir / "pg_ctl"), "-D", str(data), "-l",
                                          str(root / "log"), "-o", options, "-w", "-t", "60",
                                          "start"]), capture_output=True, text=True,
                               timeout=120)
        if start.returncode != 0:
            pytest.skip(f"PostgreSQL did not start: {start.stderr.strip()[-200:]}")
        started = True
        import psycopg

        with psycopg.connect(f"postgresql://{USER}:{password}@127.0.0.1:{port}/postgres",
                             autocommit=True) as con:
            con.execute(f"CREATE DATABASE {DATABASE}")
        yield Postgres(port=port, password=password)
    finally:
        if started:
            subprocess.run(_as_owner([str(bindir / "pg_ctl"), "-D", str(data), "-m",
                                      "immediate", "stop"]), capture_output=True, timeout=60)
        shutil.rmtree(root, ignore_errors=True)


@contextlib.contextmanager
def mlflow_on_postgres(pg: Postgres, artifacts: Path, workers: int = 1,
                       timeout: float = 900.0) -> Iterator[str]:
    """``mlflow server`` on `pg` serving the artifacts from `artifacts`, once it answers an API
    call; yields its URL. Killed (with its workers) on exit."""
    import urllib.request

    db = pg.uri().replace("postgresql://", "postgresql+psycopg://", 1)
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "mlflow", "server", "--backend-store-uri", db,
         "--serve-artifacts", "--artifacts-destination", str(artifacts), "--workers",
         str(workers), "--host", "127.0.0.1", "--port", str(port)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        env=server_env())
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + timeout
        while True:
            if proc.poll() is not None:
                pytest.skip(f"mlflow server on PostgreSQL exited ({proc.returncode})")
            with contextlib.suppress(OSError):
                with urllib.request.urlopen(f"{url}/health", timeout=5) as reply:
                    if reply.status == 200:
                        break
            if time.monotonic() > deadline:
                pytest.skip(f"mlflow server on PostgreSQL did not answer in {timeout:.0f} s")
            time.sleep(0.5)
        # the first API call of a worker opens the store (slow on a busy host): made here, so
        # the tests' clients meet a warm server
        ready = f"{url}/api/2.0/mlflow/experiments/search?max_results=1"
        with urllib.request.urlopen(ready, timeout=timeout) as reply:
            assert reply.status == 200
        yield url
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
