"""Test support: a local MLflow server or UI on a free port (loopback only), started and
killed by the tests that need one."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def server_env() -> dict[str, str]:
    """The environment of a test's MLflow server: without MLflow's job runner, whose consumer
    processes leave the server's session and would outlive a server killed by the test."""
    return {**os.environ, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}


@contextlib.contextmanager
def mlflow_process(command: str, *args: str, timeout: float = 180.0, cwd: str | None = None,
                   port: int | None = None) -> Iterator[tuple[subprocess.Popen, int]]:
    """``mlflow <command> ... --port P`` on 127.0.0.1, once it accepts connections; killed
    (with its worker processes) on exit."""
    port = free_port() if port is None else port
    proc = subprocess.Popen(
        [sys.executable, "-m", "mlflow", command, *args, "--host", "127.0.0.1",
         "--port", str(port)], cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True, env=server_env())
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.2)
        yield proc, port
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
