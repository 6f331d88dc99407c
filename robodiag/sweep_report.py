"""What a sweep (``-m``) says: each job's label on its lines, then a closing table and the
sweep's ``summary.json`` listing the jobs.

The gate names each judged job (:func:`job_labels`) and knows where it will write; after the
sweep, :func:`close_sweep` reads each job's ``summary.json``, prints one row per job (job,
overrides, verdict, headline figures, summary path) and writes ``<sweep dir>/summary.json``.
"""

from __future__ import annotations

import contextlib
import json
import sys
from collections.abc import Iterator, Sequence
from dataclasses import asdict, dataclass
from io import TextIOBase
from pathlib import Path
from typing import Any, TextIO

#: The ``hydra.job.env_set`` key that carries a judged job's label to the job (in the launcher's
#: process or a worker of its own).
LABEL_KEY = "ROBODIAG_JOB_LABEL"
WIDTH = 100
#: Summary keys that are bookkeeping, not figures.
_NOT_FIGURES = {"run_ids", "stages", "run_dir", "code_version", "tracking_uri", "ui_command",
                "ui_runs", "ui_run", "robot", "pipeline", "stage", "status", "fault_detected"}


@dataclass(frozen=True)
class SweepJob:
    """One judged job of a sweep: its number, its overrides, its label and its run dir."""

    num: int
    overrides: tuple[str, ...]
    label: str
    run_dir: str


def _printable(text: str, limit: int) -> str:
    line = "".join(c if c.isprintable() else "?" for c in text)
    return line if len(line) <= limit else line[:limit - 3] + "..."


def varying(jobs: Sequence[Sequence[str]]) -> list[list[str]]:
    """Each job's overrides that not every job shares (what tells the jobs apart)."""
    common = set(jobs[0]).intersection(*map(set, jobs[1:])) if jobs else set()
    return [[o for o in job if o not in common] for job in jobs]


def job_labels(jobs: Sequence[Sequence[str]]) -> list[str]:
    """``job <n> <overrides that tell it apart>`` for each job of a sweep, in order."""
    return [_printable(" ".join([f"job {num}", *own]), 60)
            for num, own in enumerate(varying(jobs))]


class LinePrefix(TextIOBase):
    """A text stream that writes `prefix` at the start of every line to `inner`.

    Each complete line goes out in one write, flushed at once: the lines of parallel jobs
    sharing one terminal or pipe interleave whole, never within a line.
    """

    def __init__(self, inner: TextIO, prefix: str) -> None:
        self._inner = inner
        self._prefix = prefix
        self._pending = ""  # the start of a line not yet ended
        self._at_start = True  # the next text written to `inner` starts a line

    def write(self, text: str) -> int:
        *lines, self._pending = (self._pending + text).split("\n")
        if lines:
            lead = self._prefix if self._at_start else ""
            self._inner.write(lead + "\n".join(self._prefix + line if i else line
                                               for i, line in enumerate(lines)) + "\n")
            self._inner.flush()
            self._at_start = True
        return len(text)

    def flush(self) -> None:
        if self._pending:
            self._inner.write((self._prefix if self._at_start else "") + self._pending)
            self._pending, self._at_start = "", False
        self._inner.flush()

    def fileno(self) -> int:
        return self._inner.fileno()

    def isatty(self) -> bool:
        return self._inner.isatty()

    @property
    def encoding(self) -> str:  # type: ignore[override]  # an attribute in TextIO, read-only here
        return getattr(self._inner, "encoding", "utf-8")


@contextlib.contextmanager
def labelled_output(label: str | None) -> Iterator[None]:
    """While the block runs, every line on stdout and stderr starts with ``[<label>] ``."""
    if not label:
        yield
        return
    saved = sys.stdout, sys.stderr
    prefix = f"[{label}] "
    sys.stdout, sys.stderr = LinePrefix(saved[0], prefix), LinePrefix(saved[1], prefix)
    try:
        yield
    finally:
        with contextlib.suppress(OSError, ValueError):
            sys.stdout.flush()
            sys.stderr.flush()
        sys.stdout, sys.stderr = saved


def _verdict(summary: dict[str, Any] | None) -> str:
    if summary is None:
        return "no summary"
    status = str(summary.get("status", "?"))
    if status != "finished":
        return status
    fault = summary.get("fault_detected")
    return "FAULT" if fault is True else "ok" if fault is False else "finished"


def _figures(summary: dict[str, Any] | None) -> dict[str, Any]:
    """The headline figures of a job's summary: its top-level scalars."""
    if summary is None:
        return {}
    return {k: v for k, v in summary.items() if k not in _NOT_FIGURES and v is not None
            and isinstance(v, (bool, int, float, str))}


def _shown(value: Any) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    return f"{value:.4g}" if isinstance(value, float) else str(value)


def _read(path: Path, since: float) -> dict[str, Any] | None:
    """A job's summary written by this sweep (not an earlier one into the same dir)."""
    try:
        if path.stat().st_mtime < since:
            return None
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def rows(jobs: Sequence[SweepJob], since: float) -> list[dict[str, Any]]:
    """One record per job: its label, overrides, verdict, figures and summary path."""
    own = varying([job.overrides for job in jobs])
    records = []
    for job, differing in zip(jobs, own, strict=True):
        path = Path(job.run_dir) / "summary.json"
        summary = _read(path, since)
        records.append({**asdict(job), "overrides": list(job.overrides), "varying": differing,
                        "verdict": _verdict(summary), "figures": _figures(summary),
                        "summary": str(path) if summary is not None else None})
    return records


def table(records: Sequence[dict[str, Any]], sweep_dir: Path) -> list[str]:
    """The closing table: one line per job, the summary path relative to the sweep dir."""
    def relative(path: str | None) -> str:
        if path is None:
            return "-"
        with contextlib.suppress(ValueError):
            return str(Path(path).relative_to(sweep_dir))
        return path

    cells = [(str(r["num"]), " ".join(r["varying"]) or "-", r["verdict"],
              "  ".join(f"{k}={_shown(v)}" for k, v in r["figures"].items()) or "-",
              relative(r["summary"])) for r in records]
    head = ("job", "overrides", "verdict", "figures", "summary")
    rows_ = [head, *cells]
    widths = [max(len(c[i]) for c in rows_) for i in range(5)]
    widths[1] = min(widths[1], 36)
    fixed = sum(widths[i] for i in (0, 1, 2, 4)) + 2 * 5
    widths[3] = max(10, min(widths[3], WIDTH - fixed))
    return [("  " + "  ".join(_printable(text, w).ljust(w) for text, w in zip(
        cell[:4], widths[:4], strict=True)) + "  " + cell[4]).rstrip() for cell in rows_]


def close_sweep(jobs: Sequence[SweepJob], sweep_dir: Path, since: float,
                quiet: bool = False) -> Path:
    """Write ``<sweep dir>/summary.json`` listing the jobs, and print the closing table."""
    from robodiag.atomic import write_text

    records = rows(jobs, since)
    target = sweep_dir / "summary.json"
    sweep_dir.mkdir(parents=True, exist_ok=True)
    write_text(target, json.dumps({"sweep_dir": str(sweep_dir), "jobs": records}, indent=2))
    if not quiet:
        faults = sum(r["verdict"] == "FAULT" for r in records)
        print(f"robodiag: sweep of {len(records)} job(s) in {sweep_dir}: "
              f"{faults} with a fault detected")
        for line in table(records, sweep_dir):
            print(line)
        print(f"robodiag: sweep summary {target}")
    return target
