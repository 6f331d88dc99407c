"""What every io source shares: the channel map, the timing settings, labels and classes."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

from robodiag.errors import ConfigError, DataError
from robodiag.recording import Recording
from robodiag_io.assemble import DUPLICATES, GAP_FACTOR, Report, Table, Timing, assemble
from robodiag_io.channel_map import MappedChannel, parse_channels


class Source(Protocol):
    """A registered `source`: reads real logs into one Recording (one cycle per run)."""

    def read(self) -> tuple[Recording, Report]:
        """The Recording and the report of its time stamps; DataError on bad data."""
        ...

    def files(self) -> list[str]:
        """The files it reads (their content joins the stage fingerprint)."""
        ...


class MappedSource:
    """Base of the sources: checks the map and timing settings in the constructor (no I/O)."""

    where = "data"
    source_key = "column"

    def __init__(
        self,
        channels: list,
        sample_time: float | None = None,
        samples: int | None = None,
        duplicates: str = DUPLICATES,
        gap_factor: float = GAP_FACTOR,
        max_gap: float | None = None,
        classes: dict | None = None,
        normal: list | None = None,
        recordings: str | list = "others",
    ) -> None:
        self.channels = channels
        # which runs io.acquire hands to detect: 'others' (not normal), 'all', or [classes]
        self.recordings = recordings
        self.sample_time = sample_time
        self.samples = samples
        self.duplicates = duplicates
        self.gap_factor = gap_factor
        self.max_gap = max_gap
        self.classes = classes
        self.normal = normal
        self.mapped_: list[MappedChannel] = parse_channels(channels, self.where, self.source_key)
        self.timing_ = Timing.checked(
            self.where, sample_time=sample_time, samples=samples, duplicates=duplicates,
            gap_factor=gap_factor, max_gap=max_gap,
        )
        if classes is not None and not isinstance(classes, Mapping):
            raise ConfigError(f"{self.where}.classes must map label values to class names")
        if normal is not None and (isinstance(normal, str) or not isinstance(normal, Sequence)):
            raise ConfigError(f"{self.where}.normal must be a list of class names")
        self.normal_ = tuple(str(n) for n in (normal if normal is not None else ["normal"]))

    def assemble(self, table: Table, meta: Mapping[str, Any]) -> tuple[Recording, Report]:
        return assemble(table, self.mapped_, self.timing_, self.classes, self.normal_, meta)


def existing_file(path: str, what: str) -> Path:
    """`path` as a Path; DataError if it does not exist."""
    p = Path(path)
    if not p.exists():
        raise DataError(f"{what} '{path}' does not exist; check data.path (relative paths are "
                        "from the current directory)")
    return p
