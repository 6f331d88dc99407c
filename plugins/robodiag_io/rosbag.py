"""Source ``ros2bag``: ROS 2 bags (sqlite3 or MCAP storage) read with `rosbags`, no ROS install.

One bag is one run (cycle). The map's entries name a message ``field`` (``position``,
``velocity``, ``effort`` of ``sensor_msgs/msg/JointState``, or any numeric field or array of
another type, dotted for nested ones) and an ``element`` (a joint name looked up in the
message's ``name`` list, or an index into the array). Time is the header stamp
(``time: header``) or the bag's receive time (``time: receive``).

JointState messages of one topic that share their layout (same joint names and frame id, so
the same byte length) are decoded in one vectorised pass over the raw CDR bytes; anything else
is deserialised message by message with `rosbags`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from robodiag import filecheck
from robodiag.errors import ConfigError, DataError
from robodiag.recording import Recording
from robodiag.registry import component
from robodiag_io.assemble import DUPLICATES, GAP_FACTOR, Report, Table
from robodiag_io.bagfiles import bag_reader, ros1_to_cdr
from robodiag_io.source_base import MappedSource, expand_paths

JOINT_STATE = "sensor_msgs/msg/JointState"
JOINT_STATE_ARRAYS = ("position", "velocity", "effort")
TIME_SOURCES = ("header", "receive")


def _align(pos: int, n: int) -> int:
    """Next CDR-aligned offset (alignment counts from after the 4-byte encapsulation header)."""
    rel = pos - 4
    return pos + (-rel) % n


def joint_state_layout(raw: bytes) -> dict[str, Any] | None:
    """Byte offsets of a little-endian JointState CDR message, or None if it is not one.

    Returns ``{"names": [...], "frame_id": str, "arrays": {field: (offset, count)}, "end": n}``.
    """
    if len(raw) < 12 or raw[0:2] != b"\x00\x01":  # CDR_LE
        return None
    pos = 12  # stamp: int32 sec, uint32 nanosec

    def u32(at: int) -> int:
        return int.from_bytes(raw[at : at + 4], "little")

    try:
        pos = _align(pos, 4)
        n = u32(pos)
        frame_id = raw[pos + 4 : pos + 4 + n].rstrip(b"\x00").decode()
        pos += 4 + n
        pos = _align(pos, 4)
        count = u32(pos)
        pos += 4
        names = []
        for _ in range(count):
            pos = _align(pos, 4)
            n = u32(pos)
            names.append(raw[pos + 4 : pos + 4 + n].rstrip(b"\x00").decode())
            pos += 4 + n
        arrays = {}
        for name in JOINT_STATE_ARRAYS:
            pos = _align(pos, 4)
            count = u32(pos)
            pos += 4
            if count:
                pos = _align(pos, 8)
            arrays[name] = (pos, count)
            pos += 8 * count
    except (UnicodeDecodeError, IndexError):
        return None
    if pos > len(raw) or len(raw) - pos >= 8:
        return None
    return {"names": names, "frame_id": frame_id, "arrays": arrays, "end": pos}


def decode_joint_states(raws: Sequence[bytes]) -> dict[str, Any] | None:
    """Stamps (ns) and arrays of JointState messages sharing one layout, vectorised; else None."""
    if not raws:
        return None
    layout = joint_state_layout(raws[0])
    length = len(raws[0])
    lengths = np.fromiter(map(len, raws), dtype=np.int64, count=len(raws))
    if layout is None or (lengths != length).any():
        return None
    buf = np.frombuffer(b"".join(raws), dtype=np.uint8).reshape(len(raws), length)
    variable = np.zeros(length, dtype=bool)
    variable[4:12] = True
    for offset, count in layout["arrays"].values():
        variable[offset : offset + 8 * count] = True
    fixed = np.flatnonzero(~variable)
    if not (buf[:, fixed] == buf[0, fixed]).all():
        return None  # names, frame id or array sizes change between messages
    sec = np.ascontiguousarray(buf[:, 4:8]).view("<i4").ravel().astype(np.int64)
    nsec = np.ascontiguousarray(buf[:, 8:12]).view("<u4").ravel().astype(np.int64)
    arrays = {
        name: np.ascontiguousarray(buf[:, off : off + 8 * count]).view("<f8")
        for name, (off, count) in layout["arrays"].items()
    }
    return {"stamp": sec * 1_000_000_000 + nsec, "names": layout["names"], "arrays": arrays}


@component("source", "ros2bag")
class Ros2BagSource(MappedSource):
    """ROS 2 bags (sqlite3 or MCAP): one run per bag, channels from one topic's messages.

    Args:
        path: a bag (its directory, or a .db3/.mcap file), or a list of bags.
        channels: the channel map; entries name a message ``field`` and an ``element`` (joint
            name or index).
        topic: the topic to read (default ``/joint_states``).
        time: ``header`` (header.stamp) or ``receive`` (the bag's time stamp).
        labels: one class name per bag; None: class 'unknown'.
        sample_time, samples, duplicates, gap_factor, max_gap, classes, normal, sanity,
            max_file_mb: as ``parquet`` (each file of a bag is checked against max_file_mb).
    """

    source_key = "field"

    def __init__(
        self, path: Any, channels: list, topic: str = "/joint_states", time: str = "header",
        labels: list | None = None, sample_time: float | None = None, samples: int | None = None,
        duplicates: str = DUPLICATES, gap_factor: float = GAP_FACTOR, max_gap: float | None = None,
        classes: dict | None = None, normal: list | None = None,
        recordings: str | list = "others", sanity: dict | None = None,
        max_file_mb: float = filecheck.LIMITS.max_file_mb, cycles: dict | None = None,
        stand_ins: dict | None = None,
    ) -> None:
        super().__init__(channels, sample_time, samples, duplicates, gap_factor, max_gap,
                         classes, normal, recordings, sanity, max_file_mb, cycles, stand_ins)
        self.path = path
        self.topic = topic
        self.time = time
        self.labels = labels
        self.paths_ = expand_paths(path, "bag")
        if time not in TIME_SOURCES:
            raise ConfigError(f"data.time '{time}' is not one of {', '.join(TIME_SOURCES)}")
        if labels is not None and len(labels) != len(self.paths_):
            raise ConfigError(f"data.labels has {len(labels)} classes for {len(self.paths_)} "
                              "bags; give one per bag")

    def files(self) -> list[str]:
        out = []
        for p in self.paths_:
            path = Path(p)
            out += sorted(str(f) for f in path.iterdir() if f.is_file()) if path.is_dir() \
                else [str(path)]
        return out

    def read(self) -> tuple[Recording, Report]:
        parts = [self._read_bag(p) for p in self.paths_]
        runs = np.concatenate([np.full(len(v), i) for i, (v, _, _) in enumerate(parts)])
        where = (f"ros2 bag '{self.paths_[0]}' topic {self.topic}" if len(parts) == 1
                 else f"ros2 bags topic {self.topic}")
        label = None
        if self.labels is not None:
            label = np.asarray(self.labels, dtype=str)[runs]
        table = Table(
            where=where,
            values=np.concatenate([v for v, _, _ in parts]),
            run=np.asarray(self.paths_)[runs] if len(parts) > 1 else None,
            time=np.concatenate([t for _, t, _ in parts]),
            label=label,
            rows=np.concatenate([r for _, _, r in parts]),
            names={"row": "message", "run": "bag", "label": "label",
                   "time": "header.stamp" if self.time == "header" else "receive time"},
        )
        return self.assemble(table, {"source_kind": "ros2bag", "topic": self.topic})

    def _checked_bag(self, bag: str) -> Path:
        """The bag's path after the file checks of each of its files (metadata and storage)."""
        path = Path(bag)
        limit = self.limits_.max_file_mb * 2**20
        if not path.is_dir():
            filecheck.check_regular_file(bag, "ros2 bag", limit)
            return path
        files = [f for f in path.iterdir() if f.suffix in (".yaml", ".db3", ".mcap")]
        if not files:
            raise DataError(f"ros2 bag '{bag}' is a folder without metadata.yaml, .db3 or .mcap "
                            "files; give the bag's folder or its storage file")
        for f in sorted(files):
            filecheck.check_regular_file(f, "ros2 bag file", limit)
        return path

    def _read_bag(self, bag: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(values (messages, channels), time s, message index) of the topic in one bag."""
        path = self._checked_bag(bag)
        reader_class, ros1 = bag_reader(path)
        try:
            with reader_class(path) as reader:
                conns = [c for c in reader.connections if c.topic == self.topic]
                if not conns:
                    topics = sorted({c.topic for c in reader.connections})
                    shown = ", ".join(filecheck.token(t) for t in topics[:8])
                    raise DataError(f"ros2 bag '{bag}' has no topic {self.topic} (message 0); "
                                    f"its topics: {shown or 'none'}; set data.topic")
                msgtype = conns[0].msgtype
                stamps, raws = [], []
                for _, stamp, raw in reader.messages(connections=conns):
                    stamps.append(stamp)
                    raws.append(raw)
        except DataError:
            raise
        except Exception as exc:  # noqa: BLE001 - rosbags and sqlite raise many types on bad bags
            raise DataError(
                f"ros2 bag '{bag}' topic {self.topic} cannot be read (message 0: "
                f"{type(exc).__name__}: {filecheck.library_reason(exc)}); is it a complete "
                "sqlite3/MCAP bag?"
            ) from None
        if not raws:
            raise DataError(f"ros2 bag '{bag}' topic {self.topic} has no messages (message 0)")
        receive = np.asarray(stamps, dtype=np.int64)
        if ros1:
            raws = ros1_to_cdr(raws, msgtype, bag, self.topic)
        decoded = decode_joint_states(raws) if msgtype == JOINT_STATE else None
        if decoded is None:
            decoded = self._deserialise(raws, msgtype, bag)
        time_ns = decoded["stamp"] if self.time == "header" else receive
        values = np.empty((len(raws), len(self.mapped_)), dtype=np.float64)
        for k, ch in enumerate(self.mapped_):
            values[:, k] = self._column(decoded, ch, bag) * ch.factor
        return values, time_ns.astype(np.float64) * 1e-9, np.arange(len(raws), dtype=np.int64)

    def _column(self, decoded: dict[str, Any], ch: Any, bag: str) -> np.ndarray:
        arrays = decoded["arrays"]
        if ch.source not in arrays:
            raise DataError(f"ros2 bag '{bag}' topic {self.topic}: message field '{ch.source}' "
                            f"named in the channel map does not exist (message 0); fields: "
                            f"{', '.join(filecheck.token(a) for a in arrays)}")
        arr = arrays[ch.source]
        if arr.ndim == 1:
            return arr
        element = ch.element
        if isinstance(element, str):
            if element not in decoded["names"]:
                shown = ", ".join(filecheck.token(n) for n in decoded["names"][:12])
                raise DataError(
                    f"ros2 bag '{bag}' topic {self.topic}: joint '{element}' is not in the "
                    f"messages' names (message 0: {shown})"
                )
            element = decoded["names"].index(element)
        if element is None or not 0 <= int(element) < arr.shape[1]:
            raise DataError(
                f"ros2 bag '{bag}' topic {self.topic}: field '{ch.source}' has {arr.shape[1]} "
                f"elements (message 0); give the channel an element (joint name or 0-based index)"
            )
        return arr[:, int(element)]

    def _deserialise(self, raws: list[bytes], msgtype: str, bag: str) -> dict[str, Any]:
        """Message by message with rosbags (types whose layout varies, or not JointState)."""
        from rosbags.typesys import Stores, get_typestore

        store = get_typestore(Stores.LATEST)
        fields = sorted({m.source for m in self.mapped_})
        columns: dict[str, list[Any]] = {f: [] for f in fields}
        stamps, names = [], None
        for i, raw in enumerate(raws):
            try:
                msg = store.deserialize_cdr(raw, msgtype)
            except Exception as exc:  # rosbags raises several types on bad CDR
                raise DataError(f"ros2 bag '{bag}' topic {self.topic} message {i} cannot be "
                                f"decoded as {msgtype} ({type(exc).__name__})") from None
            header = getattr(msg, "header", None)
            stamps.append(header.stamp.sec * 1_000_000_000 + header.stamp.nanosec
                          if header is not None else 0)
            msg_names = list(getattr(msg, "name", []) or [])
            if names is None:
                names = msg_names
            elif msg_names and msg_names != names:
                raise DataError(f"ros2 bag '{bag}' topic {self.topic} message {i}: its joint "
                                f"names ({len(msg_names)}) differ from message 0's "
                                f"({len(names)}); give one layout per topic")
            for f in fields:
                value: Any = msg
                for part in f.split("."):
                    value = getattr(value, part, None)
                if value is None:
                    raise DataError(f"ros2 bag '{bag}' topic {self.topic}: message field '{f}' "
                                    f"named in the channel map does not exist in {msgtype} "
                                    f"(message {i})")
                columns[f].append(np.asarray(value, dtype=np.float64))
        if self.time == "header" and not any(stamps):
            raise DataError(f"ros2 bag '{bag}' topic {self.topic}: {msgtype} has no header "
                            "stamp; set data.time=receive")
        arrays = {}
        for f, vals in columns.items():
            try:
                arrays[f] = np.stack(vals)
            except ValueError:
                raise DataError(f"ros2 bag '{bag}' topic {self.topic}: field '{f}' changes size "
                                "between messages") from None
        return {"stamp": np.asarray(stamps, dtype=np.int64), "names": names or [],
                "arrays": arrays}
