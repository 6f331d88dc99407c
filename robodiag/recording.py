"""The Recording: cycles x samples x channels with channel specs, labels and ground truth.

A Recording is what every data source and the digital twin produce and what every pipeline
consumes. It is saved as NPZ with a schema version and validated on load.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, cast

import numpy as np

from robodiag import npzfile
from robodiag.errors import DataError

SCHEMA_VERSION = 1

#: Channel kinds a Recording may carry. Joint channels carry a 1-based joint index.
CHANNEL_KINDS = {
    "q_cmd": "rad",  # commanded joint angle
    "q_fb": "rad",  # measured (encoder) joint angle
    "qd_cmd": "rad/s",  # commanded joint velocity
    "qd_fb": "rad/s",  # measured joint velocity
    "tau_cmd": "N*m",  # reference / commanded joint torque
    "tau_fb": "N*m",  # measured joint torque (or motor current scaled to torque)
    "current": "A",  # motor current
    "q_motor": "rad",  # motor-side angle (link units, after the gear)
    "acc": "m/s^2",  # accelerometer axis
    "ee_pos": "m",  # end-effector position coordinate
    "ee_vel": "m/s",  # end-effector velocity coordinate
    "force": "N",  # force/torque sensor axis
    "other": "",
}

#: Fewest samples per cycle: every derivative (``np.gradient``) and difference needs two.
MIN_SAMPLES = 2

#: Largest magnitude of a value in the channel's SI unit. No robot signal comes near it (a joint
#: turning at 10 rad/s for a year travels 3e8 rad), and float64 statistics stay exact far from
#: overflow: squares are <= 1e18, so sums of squares over even 1e12 samples stay < 1e30, where
#: values of 1e300 overflow to inf in the first variance and every statistic turns NaN.
MAX_ABS_VALUE = 1e9

#: Per-cycle label keys every Recording has.
LABEL_KEYS = ("condition", "fault", "severity", "seed")


@dataclass(frozen=True)
class ChannelSpec:
    """One named sensor signal: its kind, joint (1-based, or None), unit."""

    name: str
    kind: str
    joint: int | None = None
    unit: str = ""
    axis: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "kind": self.kind,
            "joint": self.joint,
            "unit": self.unit,
            "axis": self.axis,
        }


@dataclass
class Recording:
    """A set of cycles of sampled channels.

    Attributes:
        data: float array (cycles, samples, channels).
        channels: one ChannelSpec per channel, in data order.
        sample_time: seconds between samples.
        labels: per-cycle arrays of length `cycles`: ``condition`` (str), ``fault`` (str),
            ``severity`` (float), ``seed`` (int); more keys allowed.
        truth: per-sample injected-fault ground truth, bool (cycles, samples, components), or None.
        truth_components: the component name of each truth column (``J5``, ``L2``, ``S:q_fb_1``).
        meta: JSON-able metadata (robot, source, task, ...).
    """

    data: np.ndarray
    channels: tuple[ChannelSpec, ...]
    sample_time: float
    labels: dict[str, np.ndarray] = field(default_factory=dict)
    truth: np.ndarray | None = None
    truth_components: tuple[str, ...] = ()
    meta: dict[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ shape
    @property
    def n_cycles(self) -> int:
        return int(self.data.shape[0])

    @property
    def n_samples(self) -> int:
        return int(self.data.shape[1])

    @property
    def channel_names(self) -> tuple[str, ...]:
        return tuple(c.name for c in self.channels)

    @property
    def time(self) -> np.ndarray:
        """Sample instants in seconds, shape (samples,)."""
        return np.arange(self.n_samples) * self.sample_time

    def index(self, name: str) -> int:
        """Column of channel `name`; DataError naming the available channels if absent."""
        names = self.channel_names
        if name not in names:
            source = self.meta.get("source", "recording")
            raise DataError(
                f"channel '{name}' is missing from {source}; it has: {', '.join(names)}"
            )
        return names.index(name)

    def channel(self, name: str) -> np.ndarray:
        """Values of one channel, shape (cycles, samples)."""
        return self.data[:, :, self.index(name)]

    def has(self, name: str) -> bool:
        return name in self.channel_names

    def of_kind(self, kind: str) -> list[ChannelSpec]:
        """Channels of a kind, sorted by joint then name."""
        found = [c for c in self.channels if c.kind == kind]
        return sorted(found, key=lambda c: (c.joint or 0, c.name))

    def stack(self, kind: str) -> np.ndarray:
        """All channels of a kind, shape (cycles, samples, k), ordered by joint."""
        cols = [self.index(c.name) for c in self.of_kind(kind)]
        if not cols:
            source = self.meta.get("source", "recording")
            raise DataError(f"no channel of kind '{kind}' in {source}")
        return self.data[:, :, cols]

    def select_cycles(self, which: np.ndarray | slice | list[int]) -> Recording:
        """A Recording of a subset of cycles (labels and truth follow)."""
        labels = {k: np.asarray(v)[which] for k, v in self.labels.items()}
        truth = None if self.truth is None else self.truth[which]
        return replace(self, data=self.data[which], labels=labels, truth=truth)

    def select_channels(self, names: list[str] | tuple[str, ...]) -> Recording:
        cols = [self.index(n) for n in names]
        return replace(
            self, data=self.data[:, :, cols], channels=tuple(self.channels[i] for i in cols)
        )

    @staticmethod
    def concat(recordings: list[Recording]) -> Recording:
        """Cycles of several Recordings with the same channels and sample count."""
        first = recordings[0]
        for rec in recordings[1:]:
            if rec.channel_names != first.channel_names or rec.n_samples != first.n_samples:
                raise DataError("cannot concatenate recordings with different channels or lengths")
        labels = {
            k: np.concatenate([np.asarray(r.labels[k]) for r in recordings]) for k in first.labels
        }
        comps = sorted({c for r in recordings for c in r.truth_components})
        truth = None
        if comps:
            total = sum(r.n_cycles for r in recordings)
            truth = np.zeros((total, first.n_samples, len(comps)), bool)
            row = 0
            for r in recordings:
                for j, c in enumerate(r.truth_components):
                    part = cast(np.ndarray, r.truth)  # it names truth components
                    truth[row : row + r.n_cycles, :, comps.index(c)] = part[:, :, j]
                row += r.n_cycles
        return replace(
            first,
            data=np.concatenate([r.data for r in recordings]),
            labels=labels,
            truth=truth,
            truth_components=tuple(comps),
        )

    # ------------------------------------------------------------- validation
    def validate(self, allow_nonfinite: bool = False) -> Recording:
        """Check shapes, dtypes, labels and finiteness; raise DataError with what and how."""
        where = self.meta.get("source", "recording")
        if self.data.ndim != 3:
            raise DataError(
                f"{where}: data must be (cycles, samples, channels), got {self.data.shape}"
            )
        if not np.issubdtype(self.data.dtype, np.floating):
            raise DataError(f"{where}: data must be floating point, got {self.data.dtype}")
        if self.data.shape[2] != len(self.channels):
            raise DataError(
                f"{where}: {self.data.shape[2]} data columns but {len(self.channels)} channel specs"
            )
        names = self.channel_names
        if len(set(names)) != len(names):
            raise DataError(f"{where}: duplicate channel names in {names}")
        for c in self.channels:
            if c.kind not in CHANNEL_KINDS:
                raise DataError(
                    f"{where}: channel '{c.name}' has unknown kind '{c.kind}'; "
                    f"allowed: {', '.join(CHANNEL_KINDS)}"
                )
        if self.n_cycles < 1 or self.n_samples < MIN_SAMPLES:
            raise DataError(
                f"{where}: {self.n_cycles} cycles of {self.n_samples} samples; a recording needs "
                f">= 1 cycle of >= {MIN_SAMPLES} samples (derivatives need two); record "
                "longer ones"
            )
        if not (np.isfinite(self.sample_time) and self.sample_time > 0):
            raise DataError(f"{where}: sample_time must be > 0 s, got {self.sample_time}")
        for key in LABEL_KEYS:
            if key not in self.labels:
                raise DataError(f"{where}: per-cycle label '{key}' is missing")
        for key, values in self.labels.items():
            if len(values) != self.n_cycles:
                raise DataError(
                    f"{where}: label '{key}' has {len(values)} values for {self.n_cycles} cycles"
                )
        if self.truth is not None:
            expected = (self.n_cycles, self.n_samples, len(self.truth_components))
            if self.truth.shape != expected or self.truth.dtype != bool:
                raise DataError(f"{where}: truth must be bool {expected}, got {self.truth.shape}")
        self._check_magnitude(where)
        if not allow_nonfinite:
            bad = ~np.isfinite(self.data)
            if bad.any():
                cyc, smp, col = np.argwhere(bad)[0]
                raise DataError(
                    f"{where}: channel '{names[col]}' has {int(bad[:, :, col].sum())} NaN/inf "
                    f"values (first at cycle {cyc}, sample {smp}); clean or drop that channel"
                )
        return self

    def _check_magnitude(self, where: str) -> None:
        """DataError naming the first channel with a finite value beyond MAX_ABS_VALUE."""
        if self.data.size == 0:
            return
        flat = self.data.reshape(-1, self.data.shape[2])  # column reductions: 8x faster
        peak = np.maximum(flat.max(axis=0), -flat.min(axis=0))
        for col in np.flatnonzero(~(peak <= MAX_ABS_VALUE)):  # NaN/inf too: look closer
            values = np.abs(self.data[:, :, col])
            finite = values[np.isfinite(values)]
            top = float(finite.max()) if finite.size else 0.0
            if top > MAX_ABS_VALUE:
                spec = self.channels[col]
                raise DataError(
                    f"{where}: channel '{spec.name}' reaches {top:.3g} {spec.unit}, beyond any "
                    f"physical value (limit {MAX_ABS_VALUE:g} in SI units; statistics would "
                    "overflow); check the channel's scale or unit"
                )

    # -------------------------------------------------------------- save/load
    def save(self, path: str | os.PathLike) -> Path:
        """Write the Recording to `path` (.npz) atomically: temporary name, then rename."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        header = {
            "schema_version": SCHEMA_VERSION,
            "sample_time": self.sample_time,
            "channels": [c.to_dict() for c in self.channels],
            "truth_components": list(self.truth_components),
            "meta": self.meta,
            "label_kinds": {k: np.asarray(v).dtype.kind for k, v in self.labels.items()},
        }
        arrays: dict[str, np.ndarray] = {"data": self.data}
        for key, values in self.labels.items():
            values = np.asarray(values)
            arrays[f"label__{key}"] = values.astype(str) if values.dtype.kind == "O" else values
        if self.truth is not None:
            arrays["truth"] = self.truth
        arrays["header"] = np.array(json.dumps(header))
        return npzfile.write(path, arrays)

    @classmethod
    def load(cls, path: str | os.PathLike, verify: bool = False) -> Recording:
        """Read and validate a Recording written by `save` (no pickles are ever loaded).

        The file is checked before it is read (see `robodiag.npzfile`) and its stored digest
        is verified; `verify` also refuses a file that has none (a cached artifact).
        """
        path = Path(path)
        arrays = npzfile.read(path, "recording file", "an NPZ Recording", verify)
        try:
            header = json.loads(str(arrays["header"]))
        except (KeyError, ValueError) as exc:
            raise DataError(f"recording file '{path}' is an NPZ but not a Recording (no valid "
                            f"header: {exc}); write it with Recording.save") from None
        if not isinstance(header, dict):
            raise DataError(f"recording file '{path}' has no valid header; re-save it")
        version = header.get("schema_version")
        if version != SCHEMA_VERSION:
            raise DataError(
                f"recording '{path}' has schema version {version}, this robodiag reads "
                f"{SCHEMA_VERSION}; re-acquire or convert it"
            )
        try:
            labels = {k[len("label__") :]: v for k, v in arrays.items() if k.startswith("label__")}
            meta = dict(header.get("meta") or {})
            meta.setdefault("source", str(path))
            rec = cls(
                data=arrays["data"],
                channels=tuple(ChannelSpec(**c) for c in header["channels"]),
                sample_time=float(header["sample_time"]),
                labels=labels,
                truth=arrays.get("truth"),
                truth_components=tuple(header.get("truth_components") or ()),
                meta=meta,
            )
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise DataError(
                f"recording file '{path}' is incomplete ({type(exc).__name__}: {exc}); re-save it"
            ) from None
        return rec.validate(allow_nonfinite=True)


def make_labels(
    n_cycles: int,
    condition: str = "normal",
    fault: str = "none",
    severity: float = 0.0,
    seeds: np.ndarray | None = None,
) -> dict[str, np.ndarray]:
    """Per-cycle labels with one condition for all cycles."""
    return {
        "condition": np.full(n_cycles, condition),
        "fault": np.full(n_cycles, fault),
        "severity": np.full(n_cycles, float(severity)),
        "seed": np.arange(n_cycles) if seeds is None else np.asarray(seeds, dtype=np.int64),
    }
