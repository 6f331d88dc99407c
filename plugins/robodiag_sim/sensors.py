"""Sensor model: true twin signals -> recorded channels (noise, resolution, sample-and-hold).

The `sensors` config lists channel groups::

    sensors:
      channels:
        - {kind: q_fb, joints: [1, 2], noise: 1.0e-5, resolution: 1.0e-5, source: motor}
        - {kind: acc, axis: z, noise: 0.02}
        - {kind: ee_pos, axes: [x, y], noise: 1.0e-4, sample_time: 0.01}

``joints`` defaults to all joints; ``noise`` is a white-noise sigma and ``resolution`` a
quantisation step, both in the channel's unit (for a motor encoder, ``counts_per_rev`` instead:
one count of the motor shaft, 2π / (counts · gear ratio) rad on the link side);
``sample_time`` (a multiple of the task's) holds each value until the next update.
Sources: ``q_cmd``/``qd_cmd`` the planned motion, ``q_fb``/
``qd_fb`` the encoder on the motor side (``source: link`` for a link-side encoder), ``q_motor``
the rotor angle, ``tau_fb`` the servo torque (link side), ``current`` the motor current (servo
torque / (gear ratio * ``torque_constant`` N·m/A)), ``tau_cmd`` the feedforward torque,
``acc`` the tool accelerometer (proper acceleration in the tool frame), ``ee_pos``/``ee_vel``
the tool point in world coordinates (a camera or tracker).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from robodiag.errors import ConfigError
from robodiag.recording import CHANNEL_KINDS, ChannelSpec
from robodiag_sim.config import plain

JOINT_KINDS = ("q_cmd", "qd_cmd", "q_fb", "qd_fb", "tau_fb", "tau_cmd", "q_motor", "current")
AXES = {"x": 0, "y": 1, "z": 2}
KEYS = {
    "kind",
    "joints",
    "noise",
    "resolution",
    "sample_time",
    "source",
    "axis",
    "axes",
    "name",
    "torque_constant",
    "counts_per_rev",
}


def channel_plan(sensors_cfg: Any, robot: Any, sample_time: float) -> list[dict[str, Any]]:
    """One dict per recorded channel: spec, source signal, column, noise, resolution, hold."""
    cfg = plain(sensors_cfg)
    groups = (cfg or {}).get("channels") if isinstance(cfg, Mapping) else None
    if not groups:
        raise ConfigError(
            "sensors.channels is empty; choose a sensors config, e.g. sensors=delta_drv90l"
        )
    out: list[dict[str, Any]] = []
    for k, group in enumerate(groups):
        where = f"sensors.channels[{k}]"
        unknown = set(group) - KEYS
        if unknown:
            raise ConfigError(
                f"unknown key(s) {sorted(unknown)} in {where}; allowed: {', '.join(sorted(KEYS))}"
            )
        kind = group.get("kind")
        common = _common(group, where, sample_time)
        if kind in JOINT_KINDS:
            joints = group.get("joints") or list(range(1, robot.n_joints + 1))
            source = group.get("source", "motor")
            if source not in ("motor", "link"):
                raise ConfigError(f"{where}.source must be 'motor' or 'link', got {source!r}")
            signal = _joint_signal(kind, source)
            counts = group.get("counts_per_rev")
            if counts is not None:
                if kind not in ("q_fb", "q_motor") or "resolution" in group:
                    raise ConfigError(
                        f"{where}: counts_per_rev is the motor encoder's resolution; use it "
                        "on q_fb / q_motor channels, instead of resolution"
                    )
                if isinstance(counts, bool) or not isinstance(counts, int) or counts < 1:
                    raise ConfigError(
                        f"{where}.counts_per_rev must be an integer >= 1, got {counts!r}"
                    )
            for joint in joints:
                idx = robot.check_joint(joint, f"{where}.joints")
                spec = ChannelSpec(f"{kind}_{joint}", kind, int(joint), CHANNEL_KINDS[kind])
                scale = 1.0
                resolution = common["resolution"]
                if counts is not None:
                    # an encoder on the motor counts motor turns (gear ratio per link turn), one
                    # on the link link turns: the signal read says which
                    gear = robot.chain.joints[idx].gear_ratio if signal == "q_motor" else 1.0
                    resolution = 2.0 * np.pi / (counts * gear)
                if kind == "current":
                    kt = group.get("torque_constant")
                    if isinstance(kt, bool) or not isinstance(kt, (int, float)) or kt <= 0:
                        raise ConfigError(
                            f"{where}: a current channel needs torque_constant > 0 (N·m/A, "
                            f"motor side), got {kt!r}"
                        )
                    scale = 1.0 / (robot.chain.joints[idx].gear_ratio * kt)
                out.append(
                    {
                        "spec": spec,
                        "signal": signal,
                        "col": idx,
                        "scale": scale,
                        **common,
                        "resolution": resolution,
                    }
                )
        elif kind == "acc":
            axis = str(group.get("axis", "z"))
            if axis not in AXES:
                raise ConfigError(f"{where}.axis must be x, y or z, got {axis!r}")
            spec = ChannelSpec(group.get("name", f"acc_{axis}"), "acc", None, "m/s^2", axis)
            out.append({"spec": spec, "signal": "ee_acc", "col": AXES[axis], **common})
        elif kind in ("ee_pos", "ee_vel"):
            for axis in group.get("axes", ["x", "y", "z"]):
                if axis not in AXES:
                    raise ConfigError(f"{where}.axes must hold x, y or z, got {axis!r}")
                name = f"ee_{axis}" if kind == "ee_pos" else f"ee_v{axis}"
                spec = ChannelSpec(name, kind, None, CHANNEL_KINDS[kind], axis)
                out.append({"spec": spec, "signal": kind, "col": AXES[axis], **common})
        else:
            allowed = ", ".join((*JOINT_KINDS, "acc", "ee_pos", "ee_vel"))
            raise ConfigError(f"{where}.kind {kind!r} is not simulated; use one of {allowed}")
    names = [c["spec"].name for c in out]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ConfigError(f"sensors.channels define {sorted(dup)} more than once")
    return out


def _joint_signal(kind: str, source: str) -> str:
    return {
        "q_cmd": "cmd_q",
        "qd_cmd": "cmd_qd",
        "q_fb": "q_motor" if source == "motor" else "q_link",
        "qd_fb": "qd_motor" if source == "motor" else "qd_link",
        "q_motor": "q_motor",
        "tau_fb": "tau",
        "tau_cmd": "tau_ff",
        "current": "tau",
    }[kind]


def _common(group: Mapping[str, Any], where: str, sample_time: float) -> dict[str, Any]:
    noise = group.get("noise", 0.0)
    resolution = group.get("resolution", 0.0)
    for key, value in (("noise", noise), ("resolution", resolution)):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value < 0:
            raise ConfigError(f"{where}.{key} must be a number >= 0, got {value!r}")
    hold = 1
    if group.get("sample_time") is not None:
        ratio = float(group["sample_time"]) / sample_time
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-6:
            raise ConfigError(
                f"{where}.sample_time {group['sample_time']} s is not a whole multiple of the "
                f"task sample time {sample_time} s"
            )
        hold = int(round(ratio))
    return {"noise": float(noise), "resolution": float(resolution), "hold": hold}


def measure(
    signals: Any, plan_: list[dict[str, Any]], rngs: list[np.random.Generator],
    out: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Recorded values per channel name, (cycles, samples), with noise, quantisation and hold.

    `out` (cycles, samples, channels of `plan_`): the array to write the channels into; the
    values returned are then its columns.
    """
    traj = signals.traj
    cycles = signals.q_link.shape[0]
    samples = len(traj.t)
    sources = {
        "cmd_q": np.broadcast_to(traj.q, (cycles,) + traj.q.shape),
        "cmd_qd": np.broadcast_to(traj.qd, (cycles,) + traj.qd.shape),
    }
    if out is None:
        out = np.empty((cycles, samples, len(plan_)))
    noise = np.empty((len(rngs), len(plan_), samples))  # each cycle's draws, by channel
    for k, rng in enumerate(rngs):
        rng.standard_normal((len(plan_), samples), out=noise[k])
    channels: dict[str, np.ndarray] = {}
    for k, ch in enumerate(plan_):
        base = sources.get(ch["signal"])
        if base is None:
            base = getattr(signals, ch["signal"])
        scale = ch.get("scale", 1.0)
        values = base[:, :, ch["col"]]
        values = values * scale if scale != 1.0 else values  # x * 1.0 is x
        if ch["noise"] > 0:
            values = values + ch["noise"] * noise[:, k]
        if ch["resolution"] > 0:
            values = np.round(values / ch["resolution"]) * ch["resolution"]
        if ch["hold"] > 1:
            idx = (np.arange(values.shape[1]) // ch["hold"]) * ch["hold"]
            values = values[:, idx]
        out[:, :, k] = values
        channels[ch["spec"].name] = out[:, :, k]
    return channels
