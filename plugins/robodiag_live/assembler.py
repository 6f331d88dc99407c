"""Cycles from sample batches: one bounded buffer per robot; gaps, duplicates, out-of-order
batches and clock jumps reported, the affected cycle set aside."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from robodiag_live.stream import Batch, StreamSpec


@dataclass
class Event:
    """Something the stream did wrong: kind (gap, duplicate, out_of_order, clock_jump)."""

    robot: str
    kind: str
    cycle: int
    detail: str

    def as_dict(self) -> dict:
        return {"event": self.kind, "robot": self.robot, "cycle": self.cycle,
                "detail": self.detail}


@dataclass
class Complete:
    """A complete cycle: its samples (samples, channels), controller start time, arrival."""

    robot: str
    cycle: int
    values: np.ndarray
    t0: float
    received: float


class CycleAssembler:
    """Fills one preallocated cycle buffer from batches in order; memory is one cycle.

    A batch that continues the current cycle is copied in; the last sample completes it. A
    batch of a later cycle while the current one is incomplete means samples were lost (gap):
    the incomplete cycle is set aside. A batch already received (redelivery after a broker
    restart) is a duplicate and dropped. A batch earlier than expected but not seen before is
    out of order and sets its cycle aside. A batch whose controller time does not continue
    the cycle's clock (more than half a sample off) is a clock jump and sets the cycle aside.
    """

    def __init__(self, spec: StreamSpec) -> None:
        self.spec = spec
        self.buffer = np.empty((spec.n_samples, len(spec.channels)))
        self.cycle: int | None = None  # cycle being filled
        self.filled = 0  # samples of it received
        self.t0 = 0.0
        self.last_done = -1  # last cycle completed or set aside
        self.aside = False  # the current cycle is set aside (skip its remaining batches)
        self.completed = False  # the current cycle was judged (a batch of it is a duplicate)
        self.seen: deque[int] = deque(maxlen=1024)  # recent cycles started (bounded)

    def _start(self, batch: Batch) -> list[Event]:
        events = []
        if batch.cycle > self.last_done + 1 and self.last_done >= 0:
            missed = batch.cycle - self.last_done - 1
            events.append(Event(batch.robot, "gap", batch.cycle,
                                f"{missed} cycle(s) before it never arrived "
                                f"({self.last_done + 1}..{batch.cycle - 1})"))
        self.cycle, self.filled, self.aside, self.completed = batch.cycle, 0, False, False
        self.seen.append(batch.cycle)
        self.t0 = batch.t0 - batch.start * self.spec.sample_time
        if batch.start != 0:
            events.append(Event(batch.robot, "gap", batch.cycle,
                                f"its first {batch.start} samples never arrived; set aside"))
            self._set_aside()
        return events

    def _set_aside(self) -> None:
        self.aside = True
        if self.cycle is not None:
            self.last_done = max(self.last_done, self.cycle)

    def add(self, batch: Batch) -> tuple[list[Complete], list[Event]]:
        """Take one batch; the cycles it completes and what went wrong."""
        events: list[Event] = []
        done: list[Complete] = []
        n = batch.values.shape[0]
        if batch.cycle <= self.last_done and batch.cycle != self.cycle:
            if batch.cycle in self.seen:
                events.append(Event(batch.robot, "duplicate", batch.cycle,
                                    f"samples {batch.start}..{batch.start + n - 1} of a cycle "
                                    "already judged or set aside; dropped"))
            else:
                events.append(Event(batch.robot, "out_of_order", batch.cycle,
                                    f"samples {batch.start}..{batch.start + n - 1} arrived after "
                                    "a later cycle; set aside"))
            return done, events
        if self.cycle is None or batch.cycle > self.cycle:
            if self.cycle is not None and not self.aside and self.filled < self.spec.n_samples:
                events.append(Event(batch.robot, "gap", self.cycle,
                                    f"samples {self.filled}..{self.spec.n_samples - 1} never "
                                    "arrived; set aside"))
                self._set_aside()
            events += self._start(batch)
            if self.aside:
                return done, events
        if self.completed:
            events.append(Event(batch.robot, "duplicate", batch.cycle,
                                f"samples {batch.start}..{batch.start + n - 1} of a cycle "
                                "already judged; dropped"))
            return done, events
        if self.aside:
            return done, events
        if batch.start < self.filled:
            if batch.start + n <= self.filled:
                events.append(Event(batch.robot, "duplicate", batch.cycle,
                                    f"samples {batch.start}..{batch.start + n - 1} received "
                                    "twice; dropped"))
            else:
                events.append(Event(batch.robot, "out_of_order", batch.cycle,
                                    f"samples {batch.start}.. overlap those received; set aside"))
                self._set_aside()
            return done, events
        if batch.start > self.filled:
            kind = "gap"
            events.append(Event(batch.robot, kind, batch.cycle,
                                f"samples {self.filled}..{batch.start - 1} never arrived (or "
                                "arrive late); set aside"))
            self._set_aside()
            return done, events
        expected = self.t0 + batch.start * self.spec.sample_time
        if abs(batch.t0 - expected) > 0.5 * self.spec.sample_time:
            events.append(Event(batch.robot, "clock_jump", batch.cycle,
                                f"sample {batch.start} stamped {batch.t0:.4f} s, the cycle's "
                                f"clock says {expected:.4f} s; set aside"))
            self._set_aside()
            return done, events
        stop = min(batch.start + n, self.spec.n_samples)
        self.buffer[batch.start:stop] = batch.values[: stop - batch.start]
        self.filled = stop
        if stop == self.spec.n_samples:
            done.append(Complete(batch.robot, batch.cycle, self.buffer.copy(), self.t0,
                                 batch.received))
            self.last_done = batch.cycle
            self.aside = self.completed = True  # anything further of it is a duplicate
        return done, events
