"""The kinds the io plugin declares: each one's interface as a typing.Protocol."""

from __future__ import annotations

from robodiag.registry import kind
from robodiag_io.source_base import Source

kind("source", "reads real logs into Recordings through a channel map", Source)
