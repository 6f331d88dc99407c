"""Exceptions that the CLI turns into exit codes."""

from __future__ import annotations


class RobodiagError(Exception):
    """Base class of every error robodiag reports to the user in one line."""

    exit_code = 1


class BadInput(RobodiagError):
    """Bad config or data: one clear line (what, where, how to fix), exit code 2."""

    exit_code = 2


class ConfigError(BadInput):
    """A composed config that does not match its schema or the registry."""


class DataError(BadInput):
    """A recording or artifact that cannot be trusted (shape, NaN, schema, corruption)."""


class PipelineError(BadInput):
    """A pipeline whose DAG cannot run: cycle, missing producer, type mismatch."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (``timeout``, a CI cancel, ``docker stop``): handled like Ctrl-C, exit 143."""
