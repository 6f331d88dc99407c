"""Segmentation and alignment speed, one core: samples per second of a continuous log.

    python -m pytest tests/bench_segment.py -m benchmark -s

A 1-hour log at 1 kHz of a 6-joint arm (3.6 M rows; commanded and measured angles, torques:
18 channels) is cut into cycles by its motion (data.cycles by: motion, with the length and
shape checks), assembled, and every cycle aligned to the reference's mean motion (spc
alignment, shifts within 50 ms). A sample is one time instant of the log (one row of its 18
channels). Target: a day of log (86.4 M samples) in under 10 minutes, i.e. >= 144 k samples/s
on one core. The reference measured in the same run is a plain memory read of the same array
(one pass summing every value); the ratio to it is asserted, the absolutes printed, and the
plain assembly of the same rows as one run is printed for comparison.
"""

from __future__ import annotations

import time

import continuous_support as cs
import numpy as np
import pytest

RATE_HZ = 1000.0
HOURS = 1.0
TARGET = 86_400_000 / 600.0  # samples/s: a day of 1 kHz log in 10 minutes
#: cut + assemble + align against one memory read of the log (518 MB). Below this ratio the
#: target (25 s for the hour) holds on any machine that reads at 5 GB/s or faster (0.1 s).
MAX_RATIO = 250.0


def _log() -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(0)
    cycles = int(HOURS * 3600 / (2 * (cs.MOVE_S + cs.DWELL_S))) + 1
    q100 = cs.command(cycles, rng)
    tau100 = cs.torques(q100, rng, worn=False)
    t100 = np.arange(q100.shape[0]) * cs.SAMPLE_TIME
    n = int(HOURS * 3600 * RATE_HZ)
    t = np.arange(n) / RATE_HZ
    cols = [np.interp(t, t100, q100[:, j]) for j in range(cs.JOINTS)]
    cols += [c + rng.normal(0, cs.NOISE_Q, n) for c in cols[: cs.JOINTS]]
    cols += [np.interp(t, t100, tau100[:, j]) for j in range(cs.JOINTS)]
    return t, np.column_stack(cols)


@pytest.mark.benchmark
def test_segmentation_and_alignment_of_an_hour_at_1khz():
    from robodiag_io.assemble import Table, Timing, assemble
    from robodiag_io.channel_map import parse_channels
    from robodiag_io.segment import CycleSettings, cut
    from robodiag_spc import align, compare

    t, values = _log()
    channels = parse_channels(cs.TABLE_MAP, "bench")
    timing = Timing.checked("bench", sample_time=1.0 / RATE_HZ)
    settings = CycleSettings.parse({"by": "motion", "min_length": 1.0})

    def table() -> Table:
        return Table(where="bench", values=values, time=t, names={})

    def plain():
        return assemble(table(), channels, timing)

    def segmented():
        cut_table, seg = cut(table(), channels, settings, 1.0 / RATE_HZ)
        rec, _ = assemble(cut_table, channels, timing)
        max_shift = int(compare.MAX_SHIFT_S * RATE_HZ)
        ref, target = align.reference_motion(rec.select_cycles(np.arange(10)), "q_cmd",
                                             max_shift)
        aligned, shifts = align.align(rec, target, "q_cmd", max_shift)
        return seg, aligned

    def read() -> float:
        start = time.perf_counter()
        float(np.add.reduce(values, axis=None))
        return time.perf_counter() - start

    read()  # warm
    start = time.perf_counter()
    plain()
    base = time.perf_counter() - start
    start = time.perf_counter()
    seg, aligned = segmented()
    took = time.perf_counter() - start
    reading = min(read() for _ in range(3))
    rate = values.shape[0] / took
    print(f"\n{values.shape[0]:,} samples (time instants) x {values.shape[1]} channels: cut into "
          f"{aligned.n_cycles} cycles ({seg.summary()['set_aside']} set aside), assembled and "
          f"aligned in {took:.2f} s = {rate / 1e6:.2f} M samples/s on one core (target "
          f"{TARGET / 1e3:.0f} k samples/s): a day of 1 kHz log in {86_400_000 / rate / 60:.1f} "
          f"min (target 10 min)")
    print(f"memory read of the same array {1000 * reading:.0f} ms: ratio {took / reading:.0f} "
          f"(asserted < {MAX_RATIO:g}); plain assembly as one run {base:.2f} s "
          f"({took / base:.1f}x)")
    assert aligned.n_cycles > 1500
    assert took / reading < MAX_RATIO
