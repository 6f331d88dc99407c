"""The Ray launcher's settings, judged by the gate, and a check that its Ray head answers.

``-m hydra/launcher=ray`` runs a sweep's jobs on Ray through ``hydra-ray-launcher``. Its
``hydra.launcher.ray.init`` and ``.remote`` settings reach ``ray.init(**init)`` and
``ray.remote(**remote)``; some of Ray's keywords run code (``runtime_env`` installs packages,
sets ``LD_PRELOAD`` or names a setup hook), so only plain resource settings are accepted. A
sweep against a Ray address that does not answer stops before any job, in one line.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from typing import Any

from robodiag.errors import BadInput, ConfigError
from robodiag.plain import as_dict

#: The launcher class ``hydra/launcher=ray`` names.
RAY_LAUNCHER = "hydra_plugins.hydra_ray_launcher.ray_launcher.RayLauncher"

#: ``ray.init`` keywords a sweep may set, with the type of their value.
INIT_KEYS: dict[str, tuple[type, ...]] = {
    "address": (str, type(None)),
    "num_cpus": (int,),
    "num_gpus": (int,),
    "object_store_memory": (int,),
    "include_dashboard": (bool,),
    "log_to_driver": (bool,),
    "namespace": (str,),
}
#: ``ray.remote`` keywords (each job's resources and retries).
REMOTE_KEYS: dict[str, tuple[type, ...]] = {
    "num_cpus": (int, float),
    "num_gpus": (int, float),
    "memory": (int,),
    "max_retries": (int,),
}

_HOST_PORT = re.compile(r"^(?:ray://)?(?P<host>[A-Za-z0-9.\-]+|\[[0-9A-Fa-f:]+\]):(?P<port>\d{1,5})$")


@dataclass(frozen=True)
class RayHeadCheck:
    """How the gate checks a Ray head before a sweep."""

    #: seconds a Ray head (or Ray client server) has to answer before the sweep is refused;
    #: the environment variable ROBODIAG_RAY_TIMEOUT_S sets another
    timeout_s: float = 10.0

    @classmethod
    def from_env(cls) -> RayHeadCheck:
        text = os.environ.get("ROBODIAG_RAY_TIMEOUT_S")
        if text is None:
            return cls()
        try:
            value = float(text)
        except ValueError:
            value = -1.0
        if not value > 0:
            raise ConfigError(f"ROBODIAG_RAY_TIMEOUT_S={text[:24]!r}: give a positive number "
                              "of seconds, e.g. 10")
        return cls(timeout_s=value)


def check_installed() -> None:
    """``hydra/launcher=ray`` needs hydra-ray-launcher (and Ray): say how to install it."""
    import importlib.util

    if importlib.util.find_spec("hydra_plugins.hydra_ray_launcher") is None or (
            importlib.util.find_spec("ray") is None):
        raise ConfigError("hydra/launcher=ray needs the Ray launcher: pip install "
                          "'robodiag[scale]' (hydra-ray-launcher and Ray)")


def _check_keys(node: Any, allowed: dict[str, tuple[type, ...]], where: str) -> None:
    if node is None:
        return
    if not isinstance(node, dict):
        raise ConfigError(f"{where} must be a mapping of settings, e.g. "
                          f"+{where}.num_cpus=2")
    for key, value in node.items():
        if key not in allowed:
            raise ConfigError(f"setting '{where}.{key}' is refused: of Ray's settings a sweep "
                              f"may set only {', '.join(allowed)}")
        types = allowed[key]
        if isinstance(value, bool) and bool not in types or not isinstance(value, types):
            kind = " or ".join("null" if t is type(None) else t.__name__ for t in types)
            raise ConfigError(f"setting '{where}.{key}' takes {kind}, got "
                              f"{str(value)[:24]!r}")
        if isinstance(value, (int, float)) and not isinstance(value, bool) and value < 0:
            raise ConfigError(f"setting '{where}.{key}' must not be negative, got {value}")


def check_settings(launcher: dict[str, Any]) -> None:
    """Judge a composed ``hydra.launcher`` node of the Ray launcher (a plain container)."""
    if launcher.get("_target_") != RAY_LAUNCHER:
        return
    ray = launcher.get("ray") or {}
    if not isinstance(ray, dict):
        raise ConfigError("hydra.launcher.ray must be a mapping with init and remote")
    extra = sorted(set(ray) - {"init", "remote"})
    if extra:
        raise ConfigError(f"setting 'hydra.launcher.ray.{extra[0]}' is refused: the Ray "
                          "launcher takes hydra.launcher.ray.init and hydra.launcher.ray.remote")
    _check_keys(ray.get("init"), INIT_KEYS, "hydra.launcher.ray.init")
    _check_keys(ray.get("remote"), REMOTE_KEYS, "hydra.launcher.ray.remote")
    address = (ray.get("init") or {}).get("address")
    if address not in (None, "auto", "local") and not _HOST_PORT.match(str(address)):
        raise ConfigError(f"hydra.launcher.ray.init.address={str(address)[:40]!r}: give the "
                          "head's host:port (ray start --head prints it), ray://host:port, "
                          "auto or null (a local Ray)")


def check_head_answers(launcher: Any, check: RayHeadCheck | None = None) -> None:
    """A sweep's Ray head (``hydra.launcher.ray.init.address`` or, without one, ``RAY_ADDRESS``:
    host:port) answers Ray's gRPC within the timeout; BadInput (one line, exit 2) otherwise. A
    local Ray needs no check."""
    from omegaconf import DictConfig

    node = as_dict(launcher) if isinstance(launcher, DictConfig) else dict(launcher or {})
    if node.get("_target_") != RAY_LAUNCHER:
        return
    address = ((node.get("ray") or {}).get("init") or {}).get("address")
    source = "hydra.launcher.ray.init.address"
    if address in (None, "auto") and os.environ.get("RAY_ADDRESS"):
        address, source = os.environ["RAY_ADDRESS"], "RAY_ADDRESS"  # what ray.init reads
    if address in (None, "local"):
        return
    if address == "auto":
        if not os.path.exists("/tmp/ray/ray_current_cluster"):
            raise BadInput("hydra.launcher.ray.init.address=auto: no Ray cluster runs on this "
                           "machine (start one with ray start --head) and RAY_ADDRESS is not "
                           "set; give the head's host:port")
        else:
            return
    match = _HOST_PORT.match(str(address))
    if match is None:
        raise ConfigError(f"{source}={str(address)[:40]!r}: give the head's host:port")
    check = check or RayHeadCheck.from_env()
    target = f"{match['host']}:{match['port']}"
    if not _grpc_answers(target, check.timeout_s):
        raise BadInput(f"Ray head {target} ({source}) does not answer "
                       f"within {check.timeout_s:g} s; start it there with ray start --head "
                       f"--port={match['port']}, fix the address, or drop it to run on a local "
                       "Ray (timeout: ROBODIAG_RAY_TIMEOUT_S)")


def _grpc_answers(target: str, timeout_s: float) -> bool:
    """True when a gRPC server at `target` completes its handshake within `timeout_s`."""
    import grpc

    channel = grpc.insecure_channel(target)
    try:
        grpc.channel_ready_future(channel).result(timeout=timeout_s)
        return True
    except grpc.FutureTimeoutError:
        return False
    finally:
        channel.close()
