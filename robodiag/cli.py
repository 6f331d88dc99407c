"""`python -m robodiag`: Hydra behind a small wrapper that turns bad input into one line, exit 2."""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import NoReturn

from robodiag.exits import full_errors, reader_gone, report

__all__ = ["drop_working_dir", "entry", "full_errors", "leave", "main", "reader_gone",
           "report", "without_gl"]


def _terminate(signum: int, frame: object) -> None:
    from robodiag.errors import Terminated

    raise Terminated()


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """Turn SIGTERM into an exception, so runs end FAILED with a summary (as on Ctrl-C)."""
    import signal

    try:
        saved = signal.signal(signal.SIGTERM, _terminate)
    except ValueError:  # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, saved)


def drop_working_dir() -> None:
    """Take the working directory off ``sys.path`` ('' and its path, which ``python -m`` puts
    first), and off the path of every Python process robodiag starts (``PYTHONSAFEPATH``:
    joblib's workers), before Hydra is imported: Hydra imports every module of the
    ``hydra_plugins`` namespace it can find, and a data folder may hold one."""
    try:
        here = os.path.realpath(os.getcwd())
    except OSError:  # the working directory was removed: only '' and '.' can name it
        here = None
    sys.path[:] = [p for p in sys.path
                   if p not in ("", ".") and (here is None or os.path.realpath(p) != here)]
    os.environ["PYTHONSAFEPATH"] = "1"


def without_gl() -> None:
    """Keep MuJoCo's OpenGL back-end unloaded in this process and the ones it starts, unless
    the user chose one (``MUJOCO_GL``): robodiag renders nothing, and importing it loads GLFW,
    whose loader looks for a library in the working directory too and starts a Python
    process to load each one it finds."""
    if not os.environ.get("MUJOCO_GL", "").strip():
        os.environ["MUJOCO_GL"] = "disable"


def entry() -> NoReturn:
    """Console entry (``robodiag``, ``python -m robodiag``): :func:`drop_working_dir` and
    :func:`without_gl`, the process tuned for a short command
    (robodiag.command_tuning.tune_for_command), then :func:`main`, then :func:`leave`."""
    drop_working_dir()
    without_gl()
    from robodiag.command_tuning import tune_for_command

    tune_for_command()
    leave(main())


def leave(code: int) -> NoReturn:
    """Exit with `code` once everything is written, without the interpreter's teardown.

    Freeing the modules of MLflow, Hydra, pandas and scikit-learn one by one takes 0.6-0.9 s
    and writes nothing. The exit handlers run first (logging's flush and close, temporary
    directories' cleanup, MLflow's own), then the standard streams are flushed and the process
    ends; output that cannot be written is said on stderr and exits 120, as Python's own exit
    does. While a non-daemon thread is still alive the exit is the usual one, which waits for it.
    """
    import atexit
    import threading

    main_thread = threading.main_thread()
    if any(t is not main_thread and t.is_alive() and not t.daemon
           for t in threading.enumerate()):
        sys.exit(code)
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
    except BrokenPipeError:  # the reader went away, as reader_gone() says
        pass
    except (OSError, ValueError) as exc:  # e.g. a full disk: the output is lost
        with contextlib.suppress(OSError, ValueError):
            print(f"robodiag: error: the output could not be written ({exc})", file=sys.stderr)
        code = code or 120  # what Python's own exit gives when the final flush fails
    with contextlib.suppress(OSError, ValueError):
        sys.stderr.flush()
    os._exit(code)


def main(argv: Sequence[str] | None = None) -> int:
    """CLI entry point; returns the exit code (0 ok, 2 bad input, 1 internal, 3 fault,
    130 interrupted, 143 terminated)."""
    from robodiag.errors import Terminated

    args = list(sys.argv[1:] if argv is None else argv)
    try:
        with sigterm_as_interrupt():
            return _main(args)
    except Terminated:
        print("robodiag: terminated (SIGTERM); the runs were marked FAILED", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("robodiag: interrupted; the runs were marked FAILED", file=sys.stderr)
        return 130


def _main(args: list[str]) -> int:
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from robodiag.errors import RobodiagError
    from robodiag.guard import JudgedSweep, hydra_error_line, judge, parse_argv

    try:
        invocation = parse_argv(args)
        judged = judge(invocation)
        if invocation.help:
            from robodiag.usage import print_usage

            print_usage(invocation)
            return 0
        from robodiag import app

        app.cli_mode = True
        saved_argv = sys.argv
        sys.argv = [sys.argv[0] if sys.argv else "robodiag", *invocation.argv()]
        started = time.time()
        try:
            with full_errors():  # a run or a sweep runs the very configs that were judged
                app.run_judged_any(invocation, judged)
        finally:  # robodiag.run in the same process raises instead of exiting
            app.cli_mode = False
            sys.argv = saved_argv
        if isinstance(judged, JudgedSweep):
            from robodiag.sweep_report import close_sweep

            close_sweep(judged.plan, Path(judged.sweep_dir), started,
                        quiet=bool(judged.master.get("quiet", False)))
        from robodiag.tracking import MultirunStoreSetup

        if invocation.multirun and MultirunStoreSetup.faulty_jobs:
            jobs = MultirunStoreSetup.faulty_jobs
            print(f"robodiag: fault detected in {len(jobs)} job(s) of the sweep "
                  f"(fail_on_fault=true): {', '.join(jobs)}", file=sys.stderr)
            return 3
    except RobodiagError as exc:
        return report(exc)
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else 1
    except (HydraException, OmegaConfBaseException) as exc:
        print(f"robodiag: error: {hydra_error_line(exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        return reader_gone()
    except OSError as exc:  # e.g. a run dir that cannot be created (after Hydra's errors:
        # its MissingConfigException is an OSError too)
        print(f"robodiag: error: {exc.strerror or exc}: {exc.filename or ''}; choose a writable "
              "place (hydra.run.dir=...)", file=sys.stderr)
        return 2
    return 0
