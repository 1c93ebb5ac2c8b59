"""Engine set-up: the database URL, the SQLite/PostgreSQL connection hooks and the driver errors they raise.

SQLite by default (one file, ``results/lmcb.sqlite``), PostgreSQL through a URL (``LMCB_DB_URL``).
"""
from __future__ import annotations

import os
from pathlib import Path

from sqlalchemy import create_engine, event
from sqlalchemy import exc as sa_exc
from sqlalchemy.engine import Engine, make_url

from .errors import DatabaseError

ENV_URL = "LMCB_DB_URL"
ENV_TIMEOUT = "LMCB_DB_TIMEOUT"
DEFAULT_URL = "sqlite:///results/lmcb.sqlite"
DEFAULT_TIMEOUT_S = 30.0


def _resolve_url(url: str | None):
    """The URL object of ``url``, ``$LMCB_DB_URL`` or the default; PostgreSQL defaults to psycopg (v3)."""
    try:
        parsed = make_url(url or os.environ.get(ENV_URL) or DEFAULT_URL)
    except sa_exc.ArgumentError as exc:
        raise DatabaseError(f"not a database URL: {url!r} ({exc})") from None
    if parsed.drivername == "postgresql":  # the project's `postgres` extra installs psycopg, not psycopg2
        parsed = parsed.set(drivername="postgresql+psycopg")
    return parsed


def _sqlite_file(url) -> Path | None:
    """The database file of a SQLite URL, None for an in-memory database or another backend."""
    if url.get_backend_name() != "sqlite" or url.database in (None, "", ":memory:"):
        return None
    return Path(url.database)


def _make_engine(url, timeout_s: float) -> Engine:
    """An engine with the busy/lock timeout, WAL and foreign keys (SQLite) or lock_timeout (PostgreSQL)."""
    backend = url.get_backend_name()
    try:
        engine = create_engine(url, connect_args={"timeout": timeout_s} if backend == "sqlite" else {})
    except ImportError as exc:
        raise DatabaseError(f"no driver for {url.render_as_string(hide_password=True)} ({exc}); "
                            "for PostgreSQL install the extra: pip install 'lmcb[postgres]'") from exc
    if backend == "sqlite":
        _sqlite_events(engine)
    elif backend == "postgresql":
        _postgres_events(engine, timeout_s)
    return engine


def _sqlite_events(engine: Engine) -> None:
    """Connection pragmas, and explicit BEGIN [IMMEDIATE] in place of pysqlite's deferred, late BEGIN."""

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_conn, _record):
        dbapi_conn.isolation_level = None  # the "begin" hook below emits BEGIN itself
        cur = dbapi_conn.cursor()
        cur.execute("PRAGMA foreign_keys = ON")
        # WAL: readers (lmcb db list, the figures) never block the writer, nor it them.
        cur.execute("PRAGMA journal_mode = WAL")
        cur.close()

    @event.listens_for(engine, "begin")
    def _on_begin(conn):
        # A writer takes the write lock up front: waiting for it obeys the busy timeout, whereas a
        # deferred transaction upgrading to a write lock can fail at once with "database is locked".
        conn.exec_driver_sql("BEGIN IMMEDIATE" if conn.get_execution_options().get("lmcb_write") else "BEGIN")


def _postgres_events(engine: Engine, timeout_s: float) -> None:
    """A lock timeout per session, so that a blocked writer fails with DatabaseLocked instead of hanging."""

    @event.listens_for(engine, "connect")
    def _on_connect(dbapi_conn, _record):
        cur = dbapi_conn.cursor()
        cur.execute(f"SET lock_timeout = {int(timeout_s * 1000)}")
        cur.close()
        dbapi_conn.commit()


def _is_lock_error(exc: sa_exc.DBAPIError) -> bool:
    orig = exc.orig
    if getattr(orig, "sqlstate", None) == "55P03" or getattr(orig, "pgcode", None) == "55P03":
        return True  # PostgreSQL lock_not_available (lock_timeout)
    return any(s in str(orig).lower() for s in ("database is locked", "database table is locked",
                                                "database schema is locked"))


def _is_read_only_error(exc: sa_exc.DBAPIError) -> bool:
    """A write refused by SQLite's query_only or a PostgreSQL read-only transaction (SQLSTATE 25006)."""
    orig = exc.orig
    return (getattr(orig, "sqlstate", None) == "25006" or getattr(orig, "pgcode", None) == "25006"
            or "readonly database" in str(orig).lower())
