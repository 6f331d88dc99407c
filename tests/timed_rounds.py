"""Timing for the benchmarks (a support module, not a test module): functions timed in turn,
round after round, so that the best time of each comes from the same minutes of a machine
whose speed moves."""

from __future__ import annotations

import time
from collections.abc import Callable


def in_turn(fns: dict[str, Callable[[], object]], rounds: int,
            repeats: dict[str, int] | int = 1) -> dict[str, list[float]]:
    """CPU seconds of this thread of each of `fns` (by name), every time it ran: in each of
    `rounds` rounds each function runs `repeats` times (per name, or for all), one function
    after the other; one untimed call of each first."""
    for fn in fns.values():
        fn()
    times: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(rounds):
        for name, fn in fns.items():
            for _ in range(repeats if isinstance(repeats, int) else repeats[name]):
                start = time.thread_time()
                fn()
                times[name].append(time.thread_time() - start)
    return times
