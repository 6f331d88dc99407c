"""How a robodiag command ends: an error as one line with its exit code, a reader that went
away, Hydra told to raise instead of printing its own report."""

from __future__ import annotations

import contextlib
import os
import sys
import traceback
from collections.abc import Iterator


@contextlib.contextmanager
def full_errors() -> Iterator[None]:
    """Let Hydra raise exceptions instead of printing its own report and exiting 1."""
    saved = os.environ.get("HYDRA_FULL_ERROR")
    os.environ["HYDRA_FULL_ERROR"] = "1"
    try:
        yield
    finally:
        if saved is None:
            os.environ.pop("HYDRA_FULL_ERROR", None)
        else:
            os.environ["HYDRA_FULL_ERROR"] = saved


def report(exc: BaseException) -> int:
    """Print a robodiag error the way the CLI does; return its exit code."""
    from robodiag.errors import BadInput

    code = getattr(exc, "exit_code", 1)
    if isinstance(exc, BadInput):
        print(f"robodiag: error: {exc}", file=sys.stderr)
    else:
        if exc.__cause__ is not None:
            traceback.print_exception(exc.__cause__)
        print(f"robodiag: {exc}", file=sys.stderr)
    sys.stderr.flush()
    return code


def reader_gone() -> int:
    """The reader of stdout went away (``... | head``): nothing more to say; exit code 0.
    Later writes and the final flush go to /dev/null instead of failing again."""
    os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return 0
