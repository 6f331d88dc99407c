"""The embedded default: the twin's cycles published by a thread into an in-process queue.

Nothing listens on the network: the publisher thread and the monitor share a bounded queue,
and alarms are kept on an in-process alarm channel (``alarms``) next to the verdict log.
"""

from __future__ import annotations

import queue
import threading
import time
from collections import deque
from collections.abc import Iterator
from typing import Any

import numpy as np

from robodiag.errors import DataError
from robodiag.registry import component
from robodiag_live.stream import Batch, StreamSpec


def interleaved(feeds: dict[str, Any], spec: StreamSpec, batch: int,
                repeat: int = 1) -> Iterator[Batch]:
    """The feeds of several robots (robot id -> Recording) batch by batch in turn, as their
    controllers would send them side by side."""
    streams = [feed_batches(rec, spec, batch, repeat, robot) for robot, rec in feeds.items()]
    while streams:
        for stream in list(streams):
            item = next(stream, None)
            if item is None:
                streams.remove(stream)
            else:
                yield item


def feed_batches(feed: Any, spec: StreamSpec, batch: int, repeat: int = 1,
                 robot: str | None = None) -> Iterator[Batch]:
    """The feed Recording cut into batches of `batch` samples, in the spec's channel order,
    `repeat` times over (cycle numbers and controller time running on), sent as `robot`
    (default: the spec's)."""
    names = list(spec.channels)
    missing = [c for c in names if not feed.has(c)]
    if missing:
        raise DataError(f"twin feed lacks channel(s) {', '.join(missing)} of the baseline")
    data = feed.select_channels(names).data
    s, dt = feed.n_samples, float(feed.sample_time)
    period = s * dt
    for cycle in range(feed.n_cycles * repeat):
        c = cycle % feed.n_cycles
        for start in range(0, s, batch):
            stop = min(start + batch, s)
            yield Batch(robot or spec.robot, cycle, start, cycle * period + start * dt, dt, s,
                        np.ascontiguousarray(data[c, start:stop]))


@component("live_source", "twin")
class TwinSource:
    """The twin feed streamed in-process: `batch` samples per message, at `rate` x real time
    (null: as fast as the monitor takes them); `queue_size` messages in flight at most;
    `repeat`: the feed played this many times over (a long stream fast-forwarded). A feed of
    several robots (robot id -> Recording) is sent interleaved, batch by batch."""

    def __init__(self, batch: int = 100, rate: float | None = None, queue_size: int = 64,
                 alarms_kept: int = 1000, repeat: int = 1) -> None:
        self.batch = batch
        self.rate = rate
        self.repeat = repeat
        self.queue_size = queue_size
        self.alarms: deque[dict] = deque(maxlen=alarms_kept)
        self._queue: queue.Queue = queue.Queue(maxsize=queue_size)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._ended = False
        self.alarm_target = "in-process alarm channel (TwinSource.alarms)"

    def open(self, spec: Any, feed: Any = None) -> None:
        if feed is None:
            raise DataError("live=twin streams the twin's feed, and this stage has none; choose "
                            "a plant source (live=mqtt) or run the twin pipeline")
        if not isinstance(self.batch, int) or self.batch < 1:
            raise DataError(f"live.batch: must be a whole number of samples >= 1, got "
                            f"{self.batch!r}")
        if not isinstance(self.repeat, int) or self.repeat < 1:
            raise DataError(f"live.repeat: must be a whole number >= 1, got {self.repeat!r}")
        if isinstance(feed, dict):
            batches = interleaved(feed, spec, self.batch, self.repeat)
        else:
            batches = feed_batches(feed, spec, self.batch, self.repeat)
        self._thread = threading.Thread(target=self._publish, args=(batches,), daemon=True,
                                        name="twin-publisher")
        self._thread.start()

    def _publish(self, batches: Any) -> None:
        started = time.perf_counter()
        for b in batches:
            if self.rate:
                wait = started + (b.t0 + b.values.shape[0] * b.dt) / self.rate \
                    - time.perf_counter()
                if wait > 0 and self._stop.wait(wait):
                    break
            while not self._stop.is_set():
                try:
                    self._queue.put(b, timeout=0.1)
                    break
                except queue.Full:
                    continue
            if self._stop.is_set():
                break
        self._queue.put(None)

    def receive(self, timeout: float) -> list[Batch] | None:
        """The next batch (one per call: each is stamped when the monitor takes it)."""
        if self._ended:
            return None
        try:
            item = self._queue.get(timeout=timeout)
        except queue.Empty:
            return []
        if item is None:
            self._ended = True
            return None
        item.received = time.perf_counter()
        return [item]

    def publish(self, alarm: dict) -> None:
        self.alarms.append(alarm)

    def send(self, batch: Any) -> None:
        raise DataError("live=twin is in-process: +stage=publish needs a network transport "
                        "(live=mqtt)")

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            while True:  # let the publisher see the stop and finish
                try:
                    self._queue.get_nowait()
                except queue.Empty:
                    break
            self._thread.join(timeout=2.0)


@component("live_source", "replay")
class ReplaySource(TwinSource):
    """A recorded log replayed as if live: `data` is a data-source node like ``data=`` (e.g.
    ``{name: ros2bag, path: ..., channels: [...]}``, read by the registered source of that
    name), each of its runs one cycle, played at `rate` x its own rate (1: as recorded; null:
    as fast as the monitor takes it), `repeat` times over."""

    def __init__(self, data: Any = None, batch: int = 100, rate: float | None = 1.0,
                 queue_size: int = 64, alarms_kept: int = 1000, repeat: int = 1) -> None:
        super().__init__(batch=batch, rate=rate, queue_size=queue_size,
                         alarms_kept=alarms_kept, repeat=repeat)
        self.data = data
        self.alarm_target = "in-process alarm channel (ReplaySource.alarms)"

    def open(self, spec: Any, feed: Any = None) -> None:
        from robodiag.registry import create_from_config

        if not isinstance(self.data, dict) or "name" not in self.data:
            raise DataError("live.data: name the log to replay, e.g. {name: ros2bag, path: "
                            "run.mcap, channels: [...]} (a data source of data=)")
        rec, _report = create_from_config("source", self.data, "live.data").read()
        super().open(spec, rec)
