"""Sources ``parquet`` and ``csv``: one row per time stamp, columns named by the channel map.

Columns are read with pyarrow (only those the map names), converted to float64 column by
column and scaled into the Recording's units; a run id column splits the rows into cycles, a
label column gives each run its class, a time column (or a fixed sample time) places the
samples. Rows are named by 0-based row index in Parquet and by line number in CSV.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from robodiag import filecheck
from robodiag.errors import ConfigError, DataError
from robodiag.recording import Recording
from robodiag.registry import component
from robodiag_io import sanity as data_sanity
from robodiag_io.assemble import DUPLICATES, GAP_FACTOR, Report, Table, check_finite
from robodiag_io.channel_map import time_factor
from robodiag_io.source_base import (
    MappedSource,
    check_column_names,
    expand_paths,
    join_tables,
)


class TableSource(MappedSource):
    """Columns of a table file (see the module docstring); the file reader is the subclass's."""

    kind_name = "table"
    row_name = "row"
    first_row = 0
    header_at = "schema (before row 0)"

    def _setup(self, path: Any, run: str | None, label: str | None, time: str | None,
               time_unit: str, labels: list | None = None) -> None:
        self.path = path
        self.labels = labels  # one class per file (a continuous log per condition)
        self.run = run
        self.label = label
        self.time = time
        self.time_unit = time_unit
        self.time_factor_ = time_factor(time_unit, f"{self.where}.time_unit")

    def files(self) -> list[str]:
        return expand_paths(self.path, f"{self.kind_name} file")

    def needed(self) -> list[str]:
        cols = list(dict.fromkeys(c.source for c in self.mapped_))  # a column read once
        for extra in (self.run, self.label, self.time, *self.extra_columns()):
            if extra and extra not in cols:
                cols.append(extra)
        return cols

    def _read_table(self, path: Path, columns: list[str]) -> Any:  # -> pyarrow.Table
        raise NotImplementedError

    def _columns(self, path: Path) -> list[str]:
        raise NotImplementedError

    def _cut_line(self, path: Path) -> int | None:
        """The number of a last line without a newline (text tables), else None."""
        return None

    def extra_columns(self) -> list[str]:
        """Columns read besides the channels: the cycle column of ``cycles: {by: column}``."""
        c = self.cycles_
        mapped = {m.source for m in self.mapped_}
        if c is None or c.by != "column" or c.column is None or c.column in mapped:
            return []
        return [c.column]

    def read(self) -> tuple[Recording, Report]:
        tables = []
        for path in self.files():
            table, cut = self.read_file(path)
            if cut is not None:
                data_sanity.check_cut_line(table, cut, self.sanity_)
            check_finite(table, self.mapped_)
            tables.append(table)
        joined = join_tables(tables, self.labels, f"{self.kind_name} file")
        return self.assemble(joined, {"source_kind": self.kind_name})

    def read_file(self, path_text: str) -> tuple[Table, int | None]:
        """The rows of one file, and the number of a last line cut off (None: complete)."""
        what = f"{self.kind_name} file"
        size = filecheck.check_regular_file(path_text, what,
                                            self.limits_.max_file_mb * 2**20, allow_empty=True)
        path = Path(path_text)
        if size == 0:
            raise DataError(f"{self.kind_name} file '{path}' is empty (0 bytes: no "
                            f"{self.header_at}, no {self.row_name} {self.first_row}); give a "
                            "file with a header and data rows")
        have = self._columns(path)
        missing = [c for c in self.needed() if c not in have]
        if missing:
            shown = [filecheck.token(h) for h in have[:6]]
            more = ", ..." if len(have) > 6 else ""
            raise DataError(
                f"{self.kind_name} file '{path}': column(s) {', '.join(map(repr, missing))} "
                f"named in the channel map are missing from its {self.header_at}, which has "
                f"{len(have)} column(s) ({', '.join(shown)}{more}); check data.channels and the "
                "file's header"
            )
        cut = self._cut_line(path)
        table = self._read_table(path, self.needed())
        n = table.num_rows
        values = np.empty((n, len(self.mapped_)), dtype=np.float64, order="F")  # by column
        for k, ch in enumerate(self.mapped_):
            np.multiply(self._numeric(table, ch.source, path), ch.factor, out=values[:, k])
        time = None
        if self.time:
            time = _time_seconds(table.column(self.time), self.time_factor_)
            if time is None:
                time = self._numeric(table, self.time, path) * self.time_factor_
        rows = np.arange(n, dtype=np.int64) + self.first_row
        for name in (self.run, self.label):
            if name and table.column(name).null_count:
                import pyarrow.compute as pc

                first = int(pc.index(pc.is_null(table.column(name)), True).as_py())
                raise DataError(f"{self.kind_name} file '{path}': column {name!r} is empty at "
                                f"{self.row_name} {first + self.first_row}; every row needs one")
        t = Table(
            where=str(path),
            values=values,
            run=None if not self.run else _plain(table.column(self.run)),
            time=time,
            label=None if not self.label else _plain(table.column(self.label)),
            rows=rows,
            names={"row": self.row_name, "time": self.time or "time",
                   "label": self.label or "label", "run": self.run or "run"},
            extra={c: _plain(table.column(c)) for c in self.extra_columns()},
        )
        return t, cut

    def _numeric(self, table: Any, name: str, path: Path) -> np.ndarray:
        """A column as float64; DataError naming the first cell that is not a number."""
        import pyarrow as pa
        import pyarrow.compute as pc

        col = table.column(name)
        if pa.types.is_integer(col.type) or pa.types.is_floating(col.type) or \
                pa.types.is_boolean(col.type):
            return col.to_numpy(zero_copy_only=False).astype(np.float64, copy=False)
        if pa.types.is_null(col.type):
            raise DataError(f"{self.kind_name} file '{path}': column {name!r} is empty "
                            f"({self.row_name} {self.first_row}); fill it or drop it from the map")
        text = pc.cast(col, pa.string())
        try:
            number = pc.cast(pc.utf8_trim_whitespace(text), pa.float64())
        except pa.ArrowInvalid:
            strings = np.asarray(text.to_numpy(zero_copy_only=False), dtype=object)
            bad = _first_non_numeric(strings)
            raise DataError(
                f"{self.kind_name} file '{path}': column {name!r} {self.row_name} "
                f"{bad + self.first_row}: {filecheck.token(strings[bad])} is not a number; fix "
                "the cell or map another column"
            ) from None
        return number.to_numpy(zero_copy_only=False).astype(np.float64, copy=False)


def _first_non_numeric(strings: np.ndarray) -> int:
    """Index of the first cell that float() refuses (error path only)."""
    for i, s in enumerate(strings):
        if s is None:
            continue
        try:
            float(s)
        except ValueError:
            return i
    return 0


def _time_seconds(col: Any, factor: float) -> np.ndarray | None:
    """Seconds of a timestamp/duration column (None for plain numbers)."""
    import pyarrow as pa

    if pa.types.is_timestamp(col.type) or pa.types.is_duration(col.type):
        unit = col.type.unit
        ints = col.cast(pa.int64()).to_numpy(zero_copy_only=False)
        return ints.astype(np.float64) * {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}[unit]
    return None


def _plain(col: Any) -> np.ndarray:
    """A run-id or label column as a numpy array (strings stay strings)."""
    import pyarrow as pa

    if pa.types.is_string(col.type) or pa.types.is_large_string(col.type):
        coded = col.combine_chunks().dictionary_encode()  # few distinct values: decode once
        words = np.asarray(coded.dictionary.to_pylist(), dtype=str)
        return words[coded.indices.to_numpy(zero_copy_only=False)]
    arr = col.to_numpy(zero_copy_only=False)
    return arr.astype(str) if arr.dtype == object else arr


@component("source", "parquet")
class ParquetSource(TableSource):
    """Parquet file: columns named by the channel map, run/label/time columns.

    Args:
        path: the .parquet file.
        channels: the channel map (`robodiag_io.channel_map`).
        run: column of the run (cycle) id; None: one run.
        label: column of the class of each run; None: class 'unknown'.
        time: column of the time stamp; None: rows are samples at `sample_time`.
        time_unit: s, ms, us or ns (timestamp columns carry their own unit).
        sample_time: the Recording's sample time (s); None: the median time step.
        samples: samples per run; None: the shortest run's (others are trimmed).
        duplicates: ``error`` or ``first`` (keep the first row of a duplicated time stamp).
        gap_factor: a time step above this multiple of the sample time is a gap (reported).
        max_gap: a gap longer than this (s) is an error; None: any gap is interpolated.
        classes: label value -> class name; None: the values as they are.
        normal: the class names of normal runs (default ``[normal]``).
        sanity: the data checks (``robodiag_io.sanity``: gap share, time step, joint limits).
        max_file_mb: the largest file read (MiB).
    """

    kind_name = "parquet"

    def __init__(
        self, path: Any, channels: list, run: str | None = None, label: str | None = None,
        time: str | None = None, time_unit: str = "s", sample_time: float | None = None,
        samples: int | None = None, duplicates: str = DUPLICATES, gap_factor: float = GAP_FACTOR,
        max_gap: float | None = None, classes: dict | None = None, normal: list | None = None,
        recordings: str | list = "others", sanity: dict | None = None,
        max_file_mb: float = filecheck.LIMITS.max_file_mb, cycles: dict | None = None,
        labels: list | None = None, stand_ins: dict | None = None,
    ) -> None:
        super().__init__(channels, sample_time, samples, duplicates, gap_factor, max_gap,
                         classes, normal, recordings, sanity, max_file_mb, cycles, stand_ins)
        self._setup(path, run, label, time, time_unit, labels)

    def _columns(self, path: Path) -> list[str]:
        import pyarrow as pa
        import pyarrow.parquet as pq

        try:
            return list(pq.read_schema(path).names)
        except (pa.ArrowException, OSError) as exc:
            raise DataError(
                f"parquet file '{path}' cannot be read ({filecheck.library_reason(exc)}) at row "
                "0 (its footer: the file is truncated or not Parquet); re-export it"
            ) from None

    def _read_table(self, path: Path, columns: list[str]) -> Any:
        import pyarrow as pa
        import pyarrow.parquet as pq

        try:
            return pq.read_table(path, columns=columns)
        except (pa.ArrowException, OSError) as exc:
            raise DataError(
                f"parquet file '{path}' cannot be read ({filecheck.library_reason(exc)}) at row "
                "0; the file is truncated or corrupt; re-export it"
            ) from None


@component("source", "csv")
class CsvSource(TableSource):
    """CSV file with a header line: columns named by the channel map, run/label/time columns.

    Args: as ``parquet`` (rows are named by their line number), plus ``delimiter``.
    """

    kind_name = "csv"
    row_name = "line"
    first_row = 2  # line 1 is the header
    header_at = "header (line 1)"

    def __init__(
        self, path: Any, channels: list, run: str | None = None, label: str | None = None,
        time: str | None = None, time_unit: str = "s", sample_time: float | None = None,
        samples: int | None = None, duplicates: str = DUPLICATES, gap_factor: float = GAP_FACTOR,
        max_gap: float | None = None, classes: dict | None = None, normal: list | None = None,
        delimiter: str = ",", recordings: str | list = "others", sanity: dict | None = None,
        max_file_mb: float = filecheck.LIMITS.max_file_mb, cycles: dict | None = None,
        labels: list | None = None, columns: list | None = None, stand_ins: dict | None = None,
    ) -> None:
        super().__init__(channels, sample_time, samples, duplicates, gap_factor, max_gap,
                         classes, normal, recordings, sanity, max_file_mb, cycles, stand_ins)
        self._setup(path, run, label, time, time_unit, labels)
        if not isinstance(delimiter, str) or len(delimiter) != 1 or delimiter in "\r\n\"":
            raise ConfigError(f"data.delimiter must be one character (not a quote or newline), "
                              f"got {delimiter!r}")
        self.delimiter = delimiter
        self.columns = columns  # the column names of a CSV without a header line
        if columns is not None:
            check_column_names(columns)
            self.first_row, self.header_at = 1, "data.columns"

    def _columns(self, path: Path) -> list[str]:
        if self.columns is not None:
            return [str(c) for c in self.columns]
        limit = self.limits_.max_line_bytes
        try:
            with open(path, "rb") as fh:
                raw = fh.readline(limit + 1)
        except OSError as exc:
            raise DataError(f"csv file '{path}' cannot be read ({exc.strerror or exc})") from None
        if len(raw) > limit:
            raise DataError(f"csv file '{path}' line 1 (the header) is longer than "
                            f"{filecheck.human_size(limit)}; it is not a CSV table")
        header = raw.decode("utf-8", errors="replace").rstrip("\r\n")
        if not header.strip():
            raise DataError(f"csv file '{path}' has no header (line 1 is empty); the first line "
                            "must name the columns")
        if "\x00" in header:
            raise DataError(f"csv file '{path}' line 1 holds NUL bytes; it is not a text table")
        import csv

        try:
            names = next(csv.reader([header], delimiter=self.delimiter))
        except csv.Error as exc:
            raise DataError(f"csv file '{path}' line 1 (the header) cannot be parsed "
                            f"({filecheck.library_reason(exc)}); check data.delimiter") from None
        return [h.strip() for h in names]

    def _cut_line(self, path: Path) -> int | None:
        with open(path, "rb") as fh:
            fh.seek(-1, 2)
            if fh.read(1) == b"\n":
                return None
        return _count_lines(path) if self.sanity_.complete_lines else None

    def _read_options(self) -> Any:  # -> pyarrow.csv.ReadOptions
        """Bounded blocks; the map's column names for a CSV without a header line."""
        from pyarrow import csv

        return csv.ReadOptions(
            block_size=self.limits_.max_line_bytes,
            column_names=None if self.columns is None else [str(c) for c in self.columns])

    def _read_table(self, path: Path, columns: list[str]) -> Any:
        import pyarrow as pa
        from pyarrow import csv

        bad: list[Any] = []

        def invalid(row: Any) -> str:
            bad.append(row)
            return "error"

        try:
            return csv.read_csv(
                path,
                read_options=self._read_options(),
                parse_options=csv.ParseOptions(delimiter=self.delimiter,
                                               invalid_row_handler=invalid),
                convert_options=csv.ConvertOptions(include_columns=columns,
                                                   strings_can_be_null=True),
            )
        except (pa.ArrowException, OSError) as exc:
            if bad:
                row = bad[0]
                number = row.number if row.number is not None else self._bad_line(
                    path, row.expected_columns)
                at = f" line {number}" if number is not None else ""
                raise DataError(f"csv file '{path}'{at} has {row.actual_columns} field(s), "
                                f"expected {row.expected_columns} (the header's); fix the line "
                                "or check data.delimiter") from None
            text = str(exc)
            if "straddl" in text:
                raise DataError(f"csv file '{path}' has a line (or a quoted field) longer than "
                                f"{filecheck.human_size(self.limits_.max_line_bytes)}; it is not "
                                "a table of this kind, or a quote is not closed") from None
            if "conversion error" in text:
                return self._read_as_text(path, columns)
            raise DataError(f"csv file '{path}' cannot be parsed "
                            f"({filecheck.library_reason(exc)}); fix the line it names") from None

    def _bad_line(self, path: Path, expected: int) -> int | None:
        """The number of the first line with another field count than `expected` (error
        path only: the parser does not always tell it)."""
        import csv

        with open(path, encoding="utf-8", errors="replace", newline="") as fh:
            reader = csv.reader(fh, delimiter=self.delimiter)
            try:
                for fields in reader:
                    if fields and len(fields) != expected:
                        return reader.line_num
            except csv.Error:
                return reader.line_num
        return None

    def _read_as_text(self, path: Path, columns: list[str]) -> Any:
        """The columns as text (a later block held a value the first did not): the numbers are
        then converted by `_numeric`, which names the cell."""
        import pyarrow as pa
        from pyarrow import csv

        try:
            return csv.read_csv(
                path,
                read_options=self._read_options(),
                parse_options=csv.ParseOptions(delimiter=self.delimiter),
                convert_options=csv.ConvertOptions(
                    include_columns=columns, strings_can_be_null=True,
                    column_types={c: pa.string() for c in columns}),
            )
        except (pa.ArrowException, OSError) as exc:
            raise DataError(f"csv file '{path}' cannot be parsed "
                            f"({filecheck.library_reason(exc)})") from None


def _count_lines(path: Path) -> int:
    """Number of lines of a text file (read in blocks: bounded memory)."""
    count = 0
    with open(path, "rb") as fh:
        while block := fh.read(1 << 20):
            count += block.count(b"\n")
    return count + 1
