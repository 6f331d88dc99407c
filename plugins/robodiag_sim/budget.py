"""Memory budget of the sim stages, estimated from the config before any stage runs.

``acquire.cycles=1000000000`` or ``robot.twin.timestep=1e-9`` would otherwise grow memory until
a MemoryError, minutes later. The stages' ``check`` hook works the sizes out first:

- the recordings: cycles x samples x float64 values: each channel twice (the measured values,
  then the stacked data), the ground truth, the twin's raw sensor rows (two of ``5 n + 10``
  per sample) and the true signals cut from them (``6 n + 9``);
- one simulated cycle: the physics steps of a cycle (samples x task sample time / timestep)
  times the float64 values the twin holds per step (fine trajectory 4 n + 1, feedforward n,
  controls and their parts 7 n, MuJoCo's rollout state about 7 n + 1 and sensor data twice,
  2 (5 n + 10): 8 (21 n + 22) bytes for n joints);
- a recording file given as ``acquire.path``: the bytes its arrays unpack to (the NPZ checks
  make sure no array claims more than the file stores for it).

The sum, plus a quarter for temporaries and allocator overhead not counted above, is
refused with both figures when it exceeds ``acquire.max_memory_gb`` (default: half of the
memory available when the run starts).
"""

from __future__ import annotations

import contextlib
import math
import os
import zipfile
from pathlib import Path
from typing import Any

from robodiag.errors import ConfigError
from robodiag_sim.settings import twin_settings

GIB = 1024**3
#: Factor over the counted arrays (tests/bench_sim_memory.py: beagle2 measures 3.9-4.4 MiB per
#: added cycle against 4.4 MiB counted).
MARGIN = 1.25


def available_memory() -> int:
    """Bytes of memory available now (MemAvailable, else free physical pages)."""
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemAvailable:"):
                return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")


def memory_limit(value: float | None) -> tuple[int, str]:
    """(bytes, where it comes from) of the memory the sim stages may use: ``value`` GiB
    (``acquire.max_memory_gb``), or half of the available memory when None."""
    if value is None:
        return available_memory() // 2, "half of the available memory; set acquire.max_memory_gb"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise ConfigError(f"acquire.max_memory_gb must be a number > 0 (GiB), got {value!r}")
    return int(value * GIB), "acquire.max_memory_gb"


def _per_step_bytes(n: int) -> int:
    return 8 * (21 * n + 22)


def simulation_bytes(robot: Any, task_cfg: Any, sensors_cfg: Any, cycles: int,
                     timestep: float) -> tuple[int, int]:
    """(estimated peak bytes, physics steps per cycle) of simulating `cycles` cycles."""
    from robodiag.robot.motion import task_samples
    from robodiag_sim.sensors import channel_plan

    samples, sample_time = task_samples(task_cfg)
    if not (math.isfinite(timestep) and timestep > 0):
        raise ConfigError(f"robot.twin.timestep must be > 0 s, got {timestep}")
    steps = samples * max(1, round(sample_time / timestep))
    n = robot.n_joints
    channels = len(channel_plan(sensors_cfg, robot, sample_time))
    per_sample = 8 * (2 * channels + 1 + 2 * (5 * n + 10) + 6 * n + 9)
    counted = cycles * samples * per_sample + steps * _per_step_bytes(n)
    return int(MARGIN * counted), steps


def _refuse(what: str, need: int, limit: int, source: str, fix: str) -> ConfigError:
    return ConfigError(
        f"{what} needs about {need / GIB:.3g} GiB of memory, over the limit of "
        f"{limit / GIB:.3g} GiB ({source}); {fix}"
    )


def check_simulation(robot_cfg: Any, task_cfg: Any, sensors_cfg: Any,
                     max_memory_gb: float | None, cycles: int, where: str) -> None:
    """ConfigError when simulating `cycles` cycles of `task_cfg` would not fit the limit."""
    from robodiag.robot import load_robot

    robot = load_robot(robot_cfg)
    timestep = twin_settings(robot.config).timestep
    need, steps = simulation_bytes(robot, task_cfg, sensors_cfg, cycles, timestep)
    limit, source = memory_limit(max_memory_gb)
    if need > limit:
        raise _refuse(
            f"simulating {cycles} cycles ({where}) of {steps} physics steps each "
            f"(robot.twin.timestep={timestep:g} s)", need, limit, source,
            f"lower {where} or raise robot.twin.timestep",
        )


def check_file(path: str, max_memory_gb: float | None) -> None:
    """The recording file `path` is a regular file whose size fits the memory limit."""
    from robodiag.npzfile import check_regular_file

    size = check_regular_file(Path(path), "recording file (acquire.path)")
    if zipfile.is_zipfile(path):  # a compressed NPZ unpacks to the sizes its members state
        with contextlib.suppress(zipfile.BadZipFile, OSError), zipfile.ZipFile(path) as zf:
            size = max(size, sum(info.file_size for info in zf.infolist()))
    limit, source = memory_limit(max_memory_gb)
    if size > limit:
        raise _refuse(f"loading acquire.path '{path}' ({size / GIB:.3g} GiB)", size, limit,
                      source, "split the recording into smaller files")
