"""What every io source shares: the channel map, the timing settings, labels and classes."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

from robodiag import filecheck
from robodiag.errors import ConfigError
from robodiag.recording import Recording
from robodiag_io import sanity as data_sanity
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
    """Base of the sources: checks the map and timing settings in the constructor (no I/O).

    Every source also takes ``sanity`` (the data checks of `robodiag_io.sanity`, each named
    in its message with the setting that turns it off) and ``max_file_mb`` (the largest file
    it opens).
    """

    where = "data"
    source_key = "column"
    #: The unit the source's time column is read in (None: fixed by the format).
    time_unit: str | None = None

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
        sanity: dict | None = None,
        max_file_mb: float = filecheck.LIMITS.max_file_mb,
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
        self.sanity = sanity
        self.sanity_ = data_sanity.Sanity.checked(sanity, self.where)
        self.max_file_mb = max_file_mb
        if isinstance(max_file_mb, bool) or not isinstance(max_file_mb, (int, float)) or \
                not 0 < max_file_mb < float("inf"):
            raise ConfigError(f"{self.where}.max_file_mb must be a positive number of MiB, got "
                              f"{max_file_mb!r}")
        self.limits_ = filecheck.FileLimits(max_file_mb=float(max_file_mb))
        #: {1-based joint: (low, high) rad} of the robot the data is for (set by the stage);
        #: None: a data-only robot, angles are bounded by ``sanity.max_turns``.
        self.joint_limits_: Mapping[int, tuple[float, float]] | None = None

    def assemble(self, table: Table, meta: Mapping[str, Any],
                 cut_line: int | None = None) -> tuple[Recording, Report]:
        """The Recording of `table`, after the data sanity checks (`robodiag_io.sanity`)."""
        data_sanity.check(table, self.mapped_, self.sanity_, self.timing_,
                          self.time_unit, self.joint_limits_, cut_line)
        return assemble(table, self.mapped_, self.timing_, self.classes, self.normal_, meta)

    def checked_file(self, path: str, what: str) -> Path:
        """`path` as a Path after the file checks (regular, not empty, within max_file_mb)."""
        filecheck.check_regular_file(path, what, self.limits_.max_file_mb * 2**20)
        return Path(path)
