"""Stand-ins for channels a log lacks: the reference's motion as the command.

With ``stand_ins: {q_cmd: reference}`` in the map, a log of measured angles only gets
``q_cmd_<j>`` channels: the mean measured motion of the normal (reference) cycles, aligned
among themselves, shifted onto each cycle's own motion (whole samples, within MAX_SHIFT_S).
The command is then what this robot does when it is normal, so q_err shows how a cycle's
motion departs from it. (A torque stand-in from motor current is made by the channel map.)
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from robodiag.alignment import best_shifts, shift_cycles
from robodiag.errors import DataError
from robodiag.recording import ChannelSpec, Recording

#: Largest shift (s) between a cycle and the reference motion.
MAX_SHIFT_S = 0.05


def reference_command(rec: Recording, normal: np.ndarray) -> Recording:
    """`rec` with q_cmd_<j> channels made from the normal cycles' aligned mean q_fb."""
    measured = [c for c in rec.of_kind("q_fb") if c.joint]
    if not measured:
        raise DataError(f"{rec.meta.get('source')}: stand_ins q_cmd: reference needs q_fb "
                        "channels (measured joint angles) in the map")
    if rec.of_kind("q_cmd"):
        raise DataError(f"{rec.meta.get('source')}: the map makes q_cmd channels and asks for "
                        "a q_cmd stand-in; drop one of them")
    q = rec.data[:, :, [rec.index(c.name) for c in measured]]
    max_shift = int(round(MAX_SHIFT_S / rec.sample_time))
    ref = q[normal]
    target = ref[0]
    for _ in range(2):  # the reference aligned among itself, to its mean
        target = shift_cycles(ref, best_shifts(ref, target, max_shift)).mean(axis=0)
    shifts = -best_shifts(q, target, max_shift)  # the target moved onto each cycle
    command = shift_cycles(np.broadcast_to(target, q.shape).copy(), shifts)
    specs = tuple(ChannelSpec(name=f"q_cmd_{c.joint}", kind="q_cmd", joint=c.joint, unit="rad")
                  for c in measured)
    data = np.concatenate([rec.data, command], axis=2)
    meta = {**rec.meta, "stand_ins": {**rec.meta.get("stand_ins", {}),
                                      "q_cmd": "reference motion (aligned mean q_fb)"}}
    return replace(rec, data=data, channels=rec.channels + specs, meta=meta)
