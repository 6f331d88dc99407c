"""Samples in flight: a batch of consecutive samples of one cycle, and its JSON payload.

Payload of one message (MQTT, OPC UA string node, the in-process queue), UTF-8 JSON::

    {"robot": "delta_drv90l",      # asset id (one topic tree may carry several robots)
     "cycle": 12,                   # cycle number, counting up from the controller's start
     "start": 1200,                 # index in the cycle of the first sample of this batch
     "t0": 17.4,                    # controller time (s) of that sample
     "dt": 0.006,                   # sample time (s)
     "n_samples": 2411,             # samples in a complete cycle
     "values": {"q_cmd_1": [...], "q_fb_1": [...], ...}}   # one list per channel, same length

A channel map (``live.channels``) renames payload keys to channel names.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from robodiag.errors import DataError

#: `feed` a publisher passes to ``LiveSource.open``: it sends, it does not subscribe.
PUBLISHER = "publisher"


@dataclass(frozen=True)
class StreamSpec:
    """What a monitor expects: the channels in order, samples per cycle and the sample time;
    `units`: the robot ids of a stream of several robots of this type (one topic tree, each
    judged against its own baseline), empty for `robot` alone."""

    robot: str
    channels: tuple[str, ...]
    n_samples: int
    sample_time: float
    units: tuple[str, ...] = ()

    @property
    def robots(self) -> tuple[str, ...]:
        """The robot ids whose samples the stream carries."""
        return self.units or (self.robot,)


@dataclass
class Batch:
    """Consecutive samples of one cycle: values (samples, channels) in the spec's order."""

    robot: str
    cycle: int
    start: int
    t0: float
    dt: float
    n_samples: int
    values: np.ndarray
    received: float = 0.0  # perf_counter() when it arrived


def encode(batch: Batch, channels: tuple[str, ...]) -> bytes:
    """The JSON payload of `batch` (channels named as in the stream)."""
    return json.dumps({
        "robot": batch.robot, "cycle": int(batch.cycle), "start": int(batch.start),
        "t0": float(batch.t0), "dt": float(batch.dt), "n_samples": int(batch.n_samples),
        "values": {name: batch.values[:, k].tolist() for k, name in enumerate(channels)},
    }).encode()


def channel_names(mapping: Any) -> dict[str, str]:
    """A channel map as payload key -> channel name.

    Either a mapping ``{payload_key: channel}`` or a list like the data maps'
    ``[{key: "joint_position_{j}", joints: [1, 2], kind: q_fb}, {key: acc, channel: acc_z}]``.
    """
    if not mapping:
        return {}
    if isinstance(mapping, dict):
        return {str(k): str(v) for k, v in mapping.items()}
    out: dict[str, str] = {}
    for entry in mapping:
        if not isinstance(entry, dict) or "key" not in entry:
            raise DataError(f"live.channels: entry {entry!r} needs 'key' (and 'channel', or "
                            "'kind' with 'joints')")
        if "channel" in entry:
            out[str(entry["key"])] = str(entry["channel"])
            continue
        if "kind" not in entry or "joints" not in entry:
            raise DataError(f"live.channels: entry {entry!r} needs 'channel', or 'kind' and "
                            "'joints'")
        for j in entry["joints"]:
            out[str(entry["key"]).format(j=j)] = f"{entry['kind']}_{j}"
    return out


def decode(payload: bytes, spec: StreamSpec, names: dict[str, str], where: str) -> Batch:
    """A payload as a Batch in the spec's channel order; DataError saying what is wrong."""
    try:
        msg = json.loads(payload)
        values = msg["values"]
        renamed = {names.get(k, k): v for k, v in values.items()}
        missing = [c for c in spec.channels if c not in renamed]
        if missing:
            raise DataError(f"{where}: the stream lacks channel(s) {', '.join(missing[:6])} "
                            f"that the baseline needs; it has {', '.join(sorted(renamed)[:8])}"
                            "; fix live.channels")
        data = np.asarray([renamed[c] for c in spec.channels], dtype=np.float64).T
        return Batch(str(msg.get("robot", spec.robot)), int(msg["cycle"]), int(msg["start"]),
                     float(msg["t0"]), float(msg["dt"]), int(msg["n_samples"]),
                     data.reshape(-1, len(spec.channels)))
    except DataError:
        raise
    except (ValueError, KeyError, TypeError) as exc:
        raise DataError(f"{where}: a message is not a sample batch ({type(exc).__name__}: "
                        f"{str(exc)[:80]}); see docs/live.md for the payload") from None


def check_sample_time(batch: Batch, spec: StreamSpec, where: str) -> None:
    """DataError when the stream's sample time or cycle length differs from the baseline's."""
    if not math.isclose(batch.dt, spec.sample_time, rel_tol=1e-6):  # per batch: no numpy
        raise DataError(f"{where}: the stream is sampled every {batch.dt:g} s, the baseline "
                        f"every {spec.sample_time:g} s; resample at the source or rebuild the "
                        "baseline for this sampling")
    if batch.n_samples != spec.n_samples:
        raise DataError(f"{where}: the stream's cycles have {batch.n_samples} samples, the "
                        f"baseline's {spec.n_samples}; record the same task or rebuild the "
                        "baseline")
