"""The kinds the live plugin declares: a live source (transport) and a monitoring session."""

from __future__ import annotations

from typing import Any, Protocol

from robodiag.registry import kind


class LiveSource(Protocol):
    """Where samples come from and alarms go to (``live=``: twin, mqtt, rosbag).

    ``open`` connects (DataError naming the server and the timeout when it cannot) for a
    stream of `spec`; ``receive`` returns the batches that arrived within `timeout` seconds
    (an empty list when none; None once the stream has ended); ``publish`` sends one alarm
    (a JSON-able verdict) where a PLC or dashboard reads it; ``close`` disconnects.
    ``send`` publishes one batch (the publisher's side of the transport).
    """

    def open(self, spec: Any, feed: Any = None) -> None:
        """Connect for a stream of `spec`; `feed` is the twin's Recording (twin sources)."""

    def receive(self, timeout: float) -> Any:
        """Batches received within `timeout` s, [] if none, None when the stream ended."""

    def publish(self, alarm: dict) -> None:
        """Send one alarm out."""

    def send(self, batch: Any) -> None:
        """Publish one batch of samples."""

    def close(self) -> None:
        """Disconnect and free the transport."""


class Session(Protocol):
    """A resident monitoring session: judges each completed cycle with `judge`, diagnoses
    alarms with `diagnose`, and returns the stage outputs when it ends."""

    def run(self, judge: Any, diagnose: Any, ctx: Any) -> dict:
        """Run until the stream ends, ``monitor.cycles``/``duration``, SIGINT or SIGTERM."""


kind("live_source", "a live transport: samples in, alarms out (twin, mqtt, ...)", LiveSource)
kind("session", "a resident monitoring session over a live source", Session)
