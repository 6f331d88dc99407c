"""``tracking=server``: a shared MLflow tracking server, or its PostgreSQL database, named once
in a local file.

The server's URI is written once into a small YAML file on each machine
(``tracking.uri_file``, default ``~/.robodiag/tracking.yaml``)::

    uri: http://mlflow.plant:5000          # an `mlflow server ... --serve-artifacts`

or, for a machine that writes into the database itself::

    uri: postgresql://robodiag:secret@db.plant:5432/mlflow

``tracking.uri`` on the command line or in a config still wins. A password belongs in that
file (or in ``~/.pgpass``/``PGPASSWORD``), never in a config: every run records its config. The
password is taken out of the URI before MLflow sees it and handed to the PostgreSQL client
library through ``PGPASSWORD``, so no message, summary or run can show it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any
from urllib.parse import SplitResult, unquote, urlsplit

from robodiag.errors import BadInput, ConfigError

#: Largest local tracking file read (it holds one URI).
MAX_FILE_BYTES = 64 * 1024
#: URI schemes of a PostgreSQL database, and the SQLAlchemy driver robodiag uses for them.
POSTGRES_SCHEMES = ("postgresql", "postgres", "postgresql+psycopg")
POSTGRES_DRIVER = "postgresql+psycopg"
#: Seconds the database has to accept a connection before a run is refused.
CONNECT_TIMEOUT_S = 10


def _uri_file(cfg: Mapping[str, Any]) -> Path:
    return Path(str(cfg.get("uri_file") or "~/.robodiag/tracking.yaml")).expanduser()


def read_uri_file(path: Path) -> str | None:
    """The ``uri`` of a local tracking file; None when there is no such file. One line
    (never the file's text) when it cannot be used."""
    import yaml

    where = f"tracking file {path} (tracking.uri_file)"
    try:
        if not path.exists():
            return None
        if not path.is_file():
            raise ConfigError(f"{where} is not a regular file; write 'uri: http://host:5000' "
                              "into a file there")
        if path.stat().st_size > MAX_FILE_BYTES:
            raise ConfigError(f"{where} is larger than {MAX_FILE_BYTES} bytes; it holds one "
                              "line, 'uri: http://host:5000'")
        data = yaml.safe_load(path.read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or "not UTF-8 text"
        raise ConfigError(f"{where} cannot be read ({reason}); fix its permissions or "
                          "encoding") from None
    except yaml.YAMLError:
        raise ConfigError(f"{where} is not valid YAML; it holds one line, "
                          "'uri: http://host:5000'") from None
    if not isinstance(data, dict) or set(data) != {"uri"} or not isinstance(data["uri"], str):
        raise ConfigError(f"{where} must hold exactly one key, uri (e.g. 'uri: "
                          "http://host:5000' or 'uri: postgresql://user@host:5432/mlflow')")
    return data["uri"].strip()


def is_database(uri: str) -> bool:
    """True for a PostgreSQL database URI (as opposed to an MLflow server's http(s) URL)."""
    return uri.split("://", 1)[0] in POSTGRES_SCHEMES


def _without_password(parts: SplitResult) -> tuple[str, str | None]:
    """(the URI on robodiag's driver without its password, the password or None)."""
    password = unquote(parts.password) if parts.password is not None else None
    host = parts.netloc.rpartition("@")[2]
    user = parts.netloc.rpartition("@")[0].partition(":")[0] if "@" in parts.netloc else ""
    netloc = f"{user}@{host}" if user else host
    path = parts.path + (f"?{parts.query}" if parts.query else "")
    return f"{POSTGRES_DRIVER}://{netloc}{path}", password


def server_uri(cfg: Mapping[str, Any]) -> tuple[str, str | None]:
    """(tracking URI, artifact location or None) of ``tracking=server``: ``tracking.uri`` or
    the local tracking file's. A database password is moved into ``PGPASSWORD``."""
    given = cfg.get("uri")
    path = _uri_file(cfg)
    uri = str(given) if given else read_uri_file(path)
    if not uri:
        raise ConfigError(f"tracking=server needs the server's URI: write 'uri: "
                          f"http://host:5000' into {path} once (or set tracking.uri=... or "
                          "tracking.uri_file=...)")
    if uri.startswith(("http://", "https://")):
        return uri, None
    if not is_database(uri):
        raise ConfigError(f"tracking=server needs tracking.uri=http(s)://host:port (an MLflow "
                          f"server) or postgresql://user@host:port/db, got "
                          f"{uri.split('://', 1)[0][:16]!r}:// (the MLflow file store is not "
                          "supported)")
    try:
        parts = urlsplit(uri)
        parts.port  # noqa: B018 - raises on a port that is not a number
    except ValueError:
        raise ConfigError("tracking.uri: a PostgreSQL URI is postgresql://user@host:port/"
                          "database") from None
    if not parts.hostname or not parts.path.strip("/"):
        raise ConfigError("tracking.uri: a PostgreSQL URI names a host and a database, "
                          "postgresql://user@host:5432/mlflow")
    clean, password = _without_password(parts)
    if password is not None:
        if given:
            raise ConfigError("tracking.uri carries a password, which every run would record; "
                              f"put the URI into {path} (read only by the tracker) or the "
                              "password into ~/.pgpass")
        os.environ["PGPASSWORD"] = password
    artifacts = Path(str(cfg.get("artifacts") or "outputs/mlartifacts")).expanduser().resolve()
    return clean, artifacts.as_uri()


def check_database(uri: str, timeout_s: int = CONNECT_TIMEOUT_S) -> None:
    """A PostgreSQL tracking database accepts robodiag's login; BadInput (one line, the
    password never in it) when it does not answer, refuses the login or lacks the database."""
    if not is_database(uri):
        return
    try:
        import psycopg
    except ImportError:
        raise ConfigError("a PostgreSQL tracking store needs psycopg: pip install "
                          "'robodiag[scale]'") from None
    conninfo = uri.replace(POSTGRES_DRIVER + "://", "postgresql://", 1)
    try:
        psycopg.connect(conninfo, connect_timeout=timeout_s).close()
    except psycopg.OperationalError as exc:
        raise BadInput(f"tracking database {uri} {_refusal(exc, timeout_s)}") from None


def _refusal(exc: Exception, timeout_s: int) -> str:
    """What the database said, in robodiag's words (libpq's text is not repeated)."""
    state = getattr(exc, "sqlstate", None)
    text = str(exc).lower()
    if state in ("28P01", "28000") or "password" in text or "authentication" in text:
        return ("refused the login (wrong user or password; the password is not shown): fix "
                "the URI in the tracking file (tracking.uri_file) or ~/.pgpass")
    if state == "3D000" or ("database" in text and "does not exist" in text):
        return "has no such database: create it (createdb) or fix the URI's database name"
    if "timeout" in text or "timed out" in text:
        return (f"does not answer within {timeout_s} s: start PostgreSQL there or fix the "
                "URI's host and port")
    return ("cannot be reached (no PostgreSQL accepts connections there): start it or fix the "
            "URI's host and port")
