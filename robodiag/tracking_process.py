"""Which process owns a run: host, PID and start time as run tags, and whether it is gone."""

from __future__ import annotations

import os
import socket

#: Tags naming the process that owns a run: a RUNNING run whose process is gone is reaped.
HOST_TAG = "robodiag.host"
PID_TAG = "robodiag.pid"
PROCESS_START_TAG = "robodiag.process_start"
REAPED_TAG = "robodiag.reaped"
REAPED_BY_TAG = "robodiag.reaped_by"


def process_start(pid: int) -> str:
    """When process `pid` started, as ``<boot id>:<clock ticks since boot>`` (Linux ``/proc``);
    '' where that is not known (then only the PID is compared)."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as fh:
            fields = fh.read().rsplit(b")", 1)[1].split()
        with open("/proc/sys/kernel/random/boot_id") as fh:
            boot = fh.read().strip()
        return f"{boot}:{int(fields[19])}"
    except (OSError, IndexError, ValueError):
        return ""


def process_tags() -> dict[str, str]:
    """The host, PID and start time of this process, as run tags."""
    pid = os.getpid()
    return {HOST_TAG: socket.gethostname(), PID_TAG: str(pid),
            PROCESS_START_TAG: process_start(pid)}


def process_gone(pid_text: str, started: str) -> bool:
    """Whether the process a run's tags name no longer exists on this host: its PID is gone,
    or now belongs to a process with another start time."""
    try:
        pid = int(pid_text)
    except ValueError:
        return False
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        pass  # another user's process: alive
    now = process_start(pid)
    return bool(started and now and now != started)
