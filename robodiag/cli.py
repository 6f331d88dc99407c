"""`python -m robodiag`: Hydra behind a small wrapper that turns bad input into one line, exit 2."""

from __future__ import annotations

import contextlib
import os
import sys
import traceback
from collections.abc import Iterator, Sequence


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


def _one_line(exc: BaseException) -> str:
    """A Hydra/OmegaConf error as one line: what, where, and the choices Hydra knows."""
    from hydra.errors import MissingConfigException

    if isinstance(exc, MissingConfigException) and exc.missing_cfg_file:
        group, _, option = exc.missing_cfg_file.rpartition("/")
        options = ", ".join(o for o in (exc.options or []) if not o.endswith("_schema"))
        if group:
            plus = "+" if group in ("robot", "stage") else ""
            hint = f"{plus}{group}=<name>"
            return f"unknown {group} '{option}'; choices: {options or 'none'} ({hint})"
    text = " ".join(str(exc).split())
    cause = exc.__cause__
    key = getattr(cause, "full_key", None)
    if key and "not in" in str(cause):
        from robodiag.validate import allowed_keys_hint

        return f"unknown config key '{key}'; {allowed_keys_hint(key)}"
    if cause is not None and str(cause) and str(cause) not in text:
        text += " (" + " ".join(str(cause).split()) + ")"
    return text.replace("Error merging override ", "bad override ")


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


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point; returns the exit code (0 ok, 2 bad input, 1 internal, 3 fault)."""
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from robodiag.errors import RobodiagError
    from robodiag.validate import check_argv

    args = list(sys.argv[1:] if argv is None else argv)
    try:
        check_argv(args)
        from robodiag import app

        app.cli_mode = True
        sys.argv = [sys.argv[0] if sys.argv else "robodiag", *args]
        with full_errors():
            app.hydra_entry()
    except RobodiagError as exc:
        return report(exc)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else 1
    except (HydraException, OmegaConfBaseException) as exc:
        print(f"robodiag: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:  # e.g. a run dir that cannot be created (after Hydra's errors:
        # its MissingConfigException is an OSError too)
        print(f"robodiag: error: {exc.strerror or exc}: {exc.filename or ''}; choose a writable "
              "place (hydra.run.dir=...)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("robodiag: interrupted", file=sys.stderr)
        return 130
    return 0
