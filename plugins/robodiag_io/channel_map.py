"""Channel maps: which file column (or message field) becomes which Recording channel.

A map entry names a column, the channel kind (`robodiag.recording.CHANNEL_KINDS`), a 1-based
joint (or ``joints: [1, 2, ...]`` with ``{j}`` in the column name for one entry per joint), an
optional axis and the unit the file holds. Values are converted to the kind's unit
(deg -> rad, mA -> A, ...); ``unit: raw`` keeps uncalibrated sensor counts as they are;
``scale:`` multiplies the file values into the kind's unit (e.g. a motor torque constant).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from robodiag.errors import ConfigError
from robodiag.recording import CHANNEL_KINDS, ChannelSpec

#: Spellings of one unit.
UNIT_ALIASES = {
    "nm": "N*m", "n*m": "N*m", "n m": "N*m", "n.m": "N*m", "n·m": "N*m",
    "mnm": "mN*m", "mn*m": "mN*m", "m/s2": "m/s^2", "m/s²": "m/s^2", "°": "deg", "degree": "deg",
    "degrees": "deg", "radian": "rad", "radians": "rad", "deg/sec": "deg/s", "°/s": "deg/s",
}
#: (file unit, Recording unit) -> factor.
UNIT_FACTORS: dict[tuple[str, str], float] = {
    ("deg", "rad"): math.pi / 180.0,
    ("mrad", "rad"): 1e-3,
    ("deg/s", "rad/s"): math.pi / 180.0,
    ("mrad/s", "rad/s"): 1e-3,
    ("mA", "A"): 1e-3,
    ("mN*m", "N*m"): 1e-3,
    ("kN*m", "N*m"): 1e3,
    ("mm", "m"): 1e-3,
    ("mm/s", "m/s"): 1e-3,
    ("g", "m/s^2"): 9.80665,
    ("mm/s^2", "m/s^2"): 1e-3,
    ("mN", "N"): 1e-3,
    ("kN", "N"): 1e3,
}
UNIT_FACTORS.update({(b, a): 1.0 / f for (a, b), f in list(UNIT_FACTORS.items())})
#: Time units -> seconds.
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
#: A unit that marks uncalibrated values, kept unconverted.
RAW = "raw"
ENTRY_KEYS = {
    "column", "name", "kind", "joint", "joints", "axis", "unit", "scale", "field", "element",
    "torque_constant",
}
#: Stand-ins a map may ask for (``stand_ins: {kind: from}``).
STAND_INS = {"tau_fb": "current", "q_cmd": "reference"}


def canonical_unit(unit: str) -> str:
    """One spelling per unit ('Nm' -> 'N*m')."""
    text = str(unit).strip()
    return UNIT_ALIASES.get(text.lower(), text)


def unit_factor(unit: str, kind: str, where: str) -> tuple[float, str]:
    """(factor, Recording unit) that converts values in `unit` to channel kind `kind`."""
    target = CHANNEL_KINDS[kind]
    unit = canonical_unit(unit)
    if unit == RAW:
        return 1.0, RAW
    if kind == "other" or unit == target:
        return 1.0, unit if kind == "other" else target
    factor = UNIT_FACTORS.get((unit, target))
    if factor is None:
        known = sorted({a for a, b in UNIT_FACTORS if b == target} | {target, RAW})
        raise ConfigError(
            f"{where}: no conversion from unit '{unit}' to '{target}' (kind '{kind}'); "
            f"use one of {', '.join(known)}, or give 'scale:' to convert it yourself"
        )
    return factor, target


@dataclass(frozen=True)
class MappedChannel:
    """One Recording channel and where it comes from in the source."""

    source: str  # column name (tables) or message field (bags)
    spec: ChannelSpec
    factor: float
    element: str | int | None = None  # bags: joint name or index inside the message arrays


def _entries(raw: Mapping[str, Any], i: int, where: str) -> list[dict[str, Any]]:
    """One entry per joint of a ``joints:`` entry, with ``{j}`` filled in."""
    unknown = set(raw) - ENTRY_KEYS
    if unknown:
        raise ConfigError(
            f"{where}.channels[{i}]: unknown key(s) {sorted(unknown)}; allowed: "
            f"{', '.join(sorted(ENTRY_KEYS))}"
        )
    joints = raw.get("joints")
    if joints is None:
        return [dict(raw)]
    if "joint" in raw or not isinstance(joints, Sequence) or isinstance(joints, str):
        raise ConfigError(f"{where}.channels[{i}]: give 'joints: [1, 2, ...]' or 'joint: N'")
    out = []
    for j in joints:
        entry = {k: v for k, v in raw.items() if k != "joints"}
        entry["joint"] = j
        for key in ("column", "name", "field", "element"):
            if isinstance(entry.get(key), str):
                entry[key] = entry[key].replace("{j}", str(j))
        if isinstance(entry.get("axis"), str):
            entry["axis"] = entry["axis"].replace("{j}", str(j))
        out.append(entry)
    return out


def check_stand_ins(stand_ins: Any, where: str) -> dict[str, str]:
    """The map's ``stand_ins`` ({tau_fb: current, q_cmd: reference}); ConfigError if wrong."""
    if stand_ins is None:
        return {}
    if not isinstance(stand_ins, Mapping):
        raise ConfigError(f"{where}.stand_ins must map a channel kind to its stand-in, e.g. "
                          "{tau_fb: current, q_cmd: reference}")
    for kind, origin in stand_ins.items():
        if STAND_INS.get(str(kind)) != origin:
            raise ConfigError(f"{where}.stand_ins: {kind}: {origin!r} is not one of "
                              + ", ".join(f"{k}: {v}" for k, v in STAND_INS.items()))
    return {str(k): str(v) for k, v in stand_ins.items()}


def _torque_stand_in(m: MappedChannel, raw: Mapping[str, Any], i: int, where: str,
                     source_key: str, wanted: bool) -> MappedChannel | None:
    """The tau_fb channel a current entry's torque constant makes (None: no constant)."""
    kt = raw.get("torque_constant")
    if kt is None:
        if wanted and m.spec.kind == "current":
            raise ConfigError(
                f"{where}.channels[{i}]: current channel {m.spec.name} ({source_key} "
                f"{m.source!r}) has no torque_constant, and stand_ins asks for tau_fb from "
                "current; give torque_constant: <N*m per A> (the motor's, times the gear ratio)"
            )
        return None
    if m.spec.kind != "current":
        raise ConfigError(f"{where}.channels[{i}]: torque_constant is for kind current, not "
                          f"{m.spec.kind}")
    if isinstance(kt, bool) or not isinstance(kt, (int, float)) or not kt > 0:
        raise ConfigError(f"{where}.channels[{i}]: torque_constant {kt!r} must be a number > 0 "
                          "(N*m per A)")
    if m.spec.joint is None:
        raise ConfigError(f"{where}.channels[{i}]: a torque_constant needs the joint")
    spec = ChannelSpec(name=f"tau_fb_{m.spec.joint}", kind="tau_fb", joint=m.spec.joint,
                       unit=CHANNEL_KINDS["tau_fb"])
    return MappedChannel(source=m.source, spec=spec, factor=m.factor * float(kt),
                         element=m.element)


def parse_channels(
    channels: Any, where: str, source_key: str = "column", stand_ins: Any = None
) -> list[MappedChannel]:
    """Mapped channels of a ``channels:`` list; ConfigError naming the entry when wrong.

    A ``current`` entry with ``torque_constant`` also makes ``tau_fb_<joint>`` (current x
    constant); with ``stand_ins: {tau_fb: current}`` every current entry must give one.
    """
    wanted = check_stand_ins(stand_ins, where).get("tau_fb") == "current"
    if not isinstance(channels, Sequence) or isinstance(channels, str) or not channels:
        raise ConfigError(f"{where}.channels must be a non-empty list of channel entries")
    mapped: list[MappedChannel] = []
    for i, raw in enumerate(channels):
        if not isinstance(raw, Mapping):
            raise ConfigError(f"{where}.channels[{i}] must be a mapping {{{source_key}, kind}}")
        for entry in _entries(raw, i, where):
            mapped.append(_channel(entry, i, where, source_key))
            extra = _torque_stand_in(mapped[-1], entry, i, where, source_key, wanted)
            if extra is not None:
                mapped.append(extra)
    seen: dict[str, MappedChannel] = {}
    for m in mapped:
        first = seen.setdefault(m.spec.name, m)
        if first is not m:
            same = "the same " + source_key if first.source == m.source else \
                f"{source_key}s {first.source!r} and"
            raise ConfigError(
                f"{where}.channels: channel {m.spec.name} given twice ({same} "
                f"{m.source!r}); map each channel once, or give one entry its own 'name:'"
            )
    return mapped


def _channel(entry: dict[str, Any], i: int, where: str, source_key: str) -> MappedChannel:
    place = f"{where}.channels[{i}]"
    kind = entry.get("kind")
    if kind not in CHANNEL_KINDS:
        raise ConfigError(f"{place}: kind {kind!r} is not one of {', '.join(CHANNEL_KINDS)}")
    joint = entry.get("joint")
    if joint is not None and (isinstance(joint, bool) or not isinstance(joint, int) or joint < 1):
        raise ConfigError(f"{place}: joint {joint!r} must be a 1-based joint number")
    source = entry.get(source_key)
    if not isinstance(source, str) or not source:
        raise ConfigError(f"{place}: '{source_key}' must name the {source_key} to read")
    axis = entry.get("axis")
    name = entry.get("name") or (
        f"{kind}_{joint}" if joint is not None else f"{kind}_{axis}" if axis else source
    )
    factor, unit = unit_factor(entry.get("unit", CHANNEL_KINDS[kind]), kind, place)
    scale = entry.get("scale")
    if scale is not None:
        if isinstance(scale, bool) or not isinstance(scale, (int, float)) or scale == 0:
            raise ConfigError(f"{place}: scale {scale!r} must be a non-zero number")
        factor, unit = float(scale), CHANNEL_KINDS[kind]
    element = entry.get("element")
    spec = ChannelSpec(name=str(name), kind=kind, joint=joint, unit=unit,
                       axis=None if axis is None else str(axis))
    return MappedChannel(source=source, spec=spec, factor=factor, element=element)


def time_factor(unit: str, where: str) -> float:
    """Seconds per unit of a time column."""
    if unit not in TIME_UNITS:
        raise ConfigError(f"{where}: time_unit '{unit}' is not one of {', '.join(TIME_UNITS)}")
    return TIME_UNITS[unit]
