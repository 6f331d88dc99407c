"""What the runner hands a stage besides its inputs and config: progress and logging."""

from __future__ import annotations

import sys
import time
from collections.abc import Iterable, Iterator, Sized
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from robodiag.errors import ConfigError

T = TypeVar("T")


@dataclass
class StageContext:
    """Run-time services for a stage; a stage never does its own tracking or file I/O.

    Attributes:
        stage: canonical stage name in the pipeline (``detect``).
        plugin: registered stage plugin name (``<plugin>.detect``).
        run_dir: the Hydra run directory (read-only for stages; the runner writes there).
        quiet: suppress progress output.
        models: the model registry (the runner's tracker), for ``load_model``.
    """

    stage: str
    plugin: str
    run_dir: Path
    quiet: bool = False
    messages: list[str] = field(default_factory=list)
    models: Any = None

    def load_model(self, name: str, alias: str | None = None, version: int | None = None
                   ) -> tuple[Any, dict[str, Any]]:
        """A registered model (by alias or version) and its version info: name, version, tags."""
        if self.models is None:
            raise ConfigError(f"stage '{self.stage}' has no model registry to load '{name}' from")
        return self.models.load_model(name, alias, version)

    @property
    def tracking_uri(self) -> str | None:
        """The tracking store's URI (None with tracking=none: nothing is stored)."""
        return getattr(self.models, "uri", None)

    def search_runs(self, where: str, max_results: int = 5000) -> list[Any]:
        """Runs of the store matching the MLflow filter `where`, newest first
        (`robodiag.tracking.RunRecord`); [] without a store."""
        return [] if self.models is None else self.models.search(where, max_results)

    def run_summary(self, run_id: str) -> dict[str, Any] | None:
        """The stage summary run `run_id` computed, None if it has none."""
        return None if self.models is None else self.models.run_summary(run_id)

    def progress(
        self, items: Iterable[T], total: int | None = None, description: str = ""
    ) -> Iterator[T]:
        """Yield `items`, drawing a progress bar on stderr for long work."""
        if total is None and isinstance(items, Sized):
            total = len(items)
        if self.quiet or not sys.stderr.isatty():
            start = time.perf_counter()
            count = 0
            for item in items:
                count += 1
                yield item
            if not self.quiet and count:
                took = time.perf_counter() - start
                label = description or self.stage
                print(f"  {label}: {count} done in {took:.1f} s", file=sys.stderr)
            return
        from rich.progress import Progress

        with Progress(transient=True) as bar:
            task = bar.add_task(description or self.stage, total=total)
            for item in items:
                yield item
                bar.advance(task)

    def log(self, message: str) -> None:
        """A line for the user; kept in the stage's log artifact."""
        self.messages.append(message)
        if not self.quiet:
            import textwrap

            print(textwrap.fill(f"  [{self.stage}] {message}", 100, subsequent_indent="      ",
                                break_on_hyphens=False, break_long_words=False),
                  file=sys.stderr)
