"""The results database object: ``connect()`` opens a ``ResultsDB``, which ingests runs and claims and
reads them back as pandas DataFrames. Every write is one transaction.
"""
from __future__ import annotations

import json
import logging
import os
import re
from collections.abc import Iterable, Iterator
from contextlib import contextmanager

import pandas as pd
from sqlalchemy import MetaData, Table, delete, insert, select, text
from sqlalchemy import exc as sa_exc
from sqlalchemy.engine import Connection

from .connection import (DEFAULT_TIMEOUT_S, ENV_TIMEOUT, _is_lock_error, _is_read_only_error, _make_engine,
                         _resolve_url, _sqlite_file)
from .errors import DatabaseError, DatabaseLocked, RunNotFound
from .rows import _claim_row, _decode_run, _now, _replace_rows, _to_frame, _upsert
from .rundir import read_run_dir
from .schema import _TABLES, _VERSION_TABLE, MIGRATIONS, SCHEMA_VERSION, _stored_version

log = logging.getLogger(__name__)

_READ_ONLY_SQL = re.compile(r"^\s*(?:(?:--[^\n]*(?:\n|$)|/\*.*?\*/)\s*)*(select|with)\b", re.IGNORECASE | re.DOTALL)
_RUN_ID_PREFIX = re.compile(r"^[0-9a-f]{4,16}$")


class ResultsDB:
    """The results database: ingest runs and claims, read them back as pandas DataFrames.

    Build it with ``connect()``. Every write is one transaction; every method raises
    ``DatabaseError`` (``DatabaseLocked`` for a lock held past the timeout) with a message naming
    the database.
    """

    def __init__(self, url=None, *, timeout_s: float | None = None, create: bool = True,
                 migrate_to: int | None = None):
        self.url = _resolve_url(url)
        self.timeout_s = float(os.environ.get(ENV_TIMEOUT, DEFAULT_TIMEOUT_S)) if timeout_s is None else timeout_s
        self.path = _sqlite_file(self.url)
        self.where = str(self.path.resolve()) if self.path else self.url.render_as_string(hide_password=True)
        if self.path is not None:
            if not create and not self.path.exists():
                raise DatabaseError(f"no results database at {self.where}: ingest a run first "
                                    "(lmcb db ingest RUN_DIR --profile P) or pass --url")
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self.engine = _make_engine(self.url, self.timeout_s)
        try:
            self._migrate(SCHEMA_VERSION if migrate_to is None else migrate_to)
            self._tables = self._reflect()
        except BaseException:
            self.engine.dispose()  # no pooled connection left holding the file
            raise

    def close(self) -> None:
        """Release the connection pool (the file stays as it is)."""
        self.engine.dispose()

    def __enter__(self) -> ResultsDB:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __repr__(self) -> str:
        return f"ResultsDB({self.where!r}, schema v{self.schema_version})"

    # -- transactions and errors ---------------------------------------------------------------------
    @contextmanager
    def _errors(self, action: str) -> Iterator[None]:
        """Translate driver errors into DatabaseError / DatabaseLocked messages naming the database."""
        try:
            yield
        except sa_exc.DBAPIError as exc:
            if _is_lock_error(exc):
                raise DatabaseLocked(
                    f"the results database {self.where} is locked by another writer (still locked after "
                    f"{self.timeout_s:g} s): the {action} wrote nothing, and every result already in the "
                    f"database is intact. Wait for the other writer (an ingest or the pipeline) to finish and "
                    f"retry, or wait longer with {ENV_TIMEOUT}=SECONDS.") from exc
            raise DatabaseError(f"{action} on {self.where} failed: {exc.orig}") from exc
        except sa_exc.SQLAlchemyError as exc:
            raise DatabaseError(f"{action} on {self.where} failed: {exc}") from exc

    @contextmanager
    def _write(self, action: str) -> Iterator[Connection]:
        """One write transaction: committed when the block ends, rolled back entirely if it raises."""
        with self._errors(action), self.engine.connect() as conn:
            conn.execution_options(lmcb_write=True)
            with conn.begin():
                yield conn

    @contextmanager
    def _read(self, action: str) -> Iterator[Connection]:
        with self._errors(action), self.engine.connect() as conn:
            yield conn

    def _frame(self, stmt, action: str) -> pd.DataFrame:
        with self._read(action) as conn:
            return _to_frame(conn.execute(stmt))

    def _table(self, name: str) -> Table:
        try:
            return self._tables[name]
        except KeyError:
            raise DatabaseError(f"{self.where} has no table {name!r} (schema v{self.schema_version}; "
                                f"this code knows v{SCHEMA_VERSION})") from None

    # -- schema ----------------------------------------------------------------------------------------
    @property
    def schema_version(self) -> int:
        """The highest migration applied to this database."""
        with self._read("reading the schema version") as conn:
            return _stored_version(conn)

    def _migrate(self, target: int) -> None:
        """Apply the pending migrations up to ``target``, each in its own transaction."""
        if not 0 <= target <= SCHEMA_VERSION:
            raise ValueError(f"schema version {target} is not in 0..{SCHEMA_VERSION}")
        current = self.schema_version
        if current > SCHEMA_VERSION:
            raise DatabaseError(f"{self.where} has schema v{current}, newer than this code (v{SCHEMA_VERSION}): "
                                "update lmcb before using it")
        for step in MIGRATIONS:
            if not current < step.version <= target:
                continue
            with self._write(f"migration to schema v{step.version}") as conn:
                if conn.dialect.name == "postgresql":  # SQLite's BEGIN IMMEDIATE already serialises this
                    conn.execute(text("SELECT pg_advisory_xact_lock(7420611)"))
                _VERSION_TABLE.create(conn, checkfirst=True)
                if _stored_version(conn) >= step.version:
                    continue  # another process applied it while we waited for the lock
                step.apply(conn)
                conn.execute(insert(_VERSION_TABLE).values(version=step.version, description=step.description,
                                                           applied=_now()))
            log.info("%s: schema migrated to v%d (%s)", self.where, step.version, step.description)

    def _reflect(self) -> dict[str, Table]:
        md = MetaData()
        with self._read("reading the schema") as conn:
            md.reflect(conn, only=lambda name, _md: name in _TABLES)
        return dict(md.tables)

    # -- ingest ----------------------------------------------------------------------------------------
    def ingest_run(self, run_dir, profile: str, artefacts=()) -> str:
        """Ingest a run directory (``results/<profile>/<case_id>/``) and return its run id.

        Idempotent: ingesting the same run (same config and code version) again replaces its row,
        metrics and artefacts; a different config or code version is a new run beside the old one.
        Transactional: on any failure nothing of this ingest is written. ``artefacts``: ``(path,
        kind)`` pairs or ``{path: kind}``, added to the run's own record/rates/profiles files.
        """
        bundle = read_run_dir(run_dir, profile, artefacts)
        now = _now()
        row = {**bundle.run, "first_ingested": now, "ingested": now}
        with self._write(f"ingest of {run_dir}") as conn:
            _upsert(conn, self._table("runs"), row, key=("run_id",), keep=("first_ingested",))
            _replace_rows(conn, self._table("metrics"), bundle.run_id, bundle.metrics)
            _replace_rows(conn, self._table("artefacts"), bundle.run_id, bundle.artefacts)
        log.info("ingested %s (%s, %s) as run %s: %d metric values, %d artefacts", run_dir, bundle.run["case_id"],
                 profile, bundle.run_id, len(bundle.metrics), len(bundle.artefacts))
        return bundle.run_id

    def record_claims(self, run_id: str | None, rows: Iterable[dict], *, profile: str | None = None) -> int:
        """Record claim verdicts, replacing earlier rows of the same claim ids for this run (or profile).

        ``run_id`` None records claims over several runs, kept apart by ``profile``. Each row has
        ``claim_id``, ``verdict`` (holds | fails | inconclusive) and optionally ``metric``,
        ``value``, ``threshold`` and ``details`` (a JSON-able dict). Returns the number of rows.
        """
        claims = self._table("claims")
        if run_id is not None:
            run_id = self._resolve_run_id(run_id)
            profile = profile or self.run(run_id)["profile"]
        prepared = [_claim_row(row, run_id, profile) for row in rows]
        ids = sorted({r["claim_id"] for r in prepared})
        with self._write("recording claims") as conn:
            stale = delete(claims).where(claims.c.claim_id.in_(ids))
            stale = stale.where(claims.c.run_id == run_id if run_id else
                                (claims.c.run_id.is_(None)) & (claims.c.profile == profile))
            conn.execute(stale)
            if prepared:
                conn.execute(insert(claims), prepared)
        return len(prepared)

    # -- reading -----------------------------------------------------------------------------------------
    def runs(self, *, with_config: bool = False, **filters) -> pd.DataFrame:
        """One row per run, filtered by column values (``profile="smoke"``, ``status=["failed", ...]``).

        The JSON columns are left out; ``with_config=True`` adds the resolved config as dicts.
        """
        runs = self._table("runs")
        cols = [c for c in runs.c if not c.name.endswith("_json")]
        stmt = select(*cols, *([runs.c.config_json] if with_config else []))
        for key, value in filters.items():
            if key not in runs.c:
                raise ValueError(f"runs() has no column {key!r}; columns: {', '.join(c.name for c in cols)}")
            col = runs.c[key]
            many = isinstance(value, (list, tuple, set, frozenset))
            stmt = stmt.where(col.in_(list(value)) if many else col == value)
        frame = self._frame(stmt.order_by(runs.c.case_id, runs.c.profile, runs.c.started), "listing runs")
        if with_config:
            frame["config"] = [json.loads(s) for s in frame.pop("config_json")]
        return frame

    def metrics(self, run_ids=None, names=None) -> pd.DataFrame:
        """Metric values in long form: run_id, case_id, profile, name, time, value (ordered by time)."""
        metrics, runs = self._table("metrics"), self._table("runs")
        stmt = (select(metrics.c.run_id, runs.c.case_id, runs.c.profile, metrics.c.name, metrics.c.time,
                       metrics.c.value)
                .join(runs, runs.c.run_id == metrics.c.run_id)
                .order_by(metrics.c.run_id, metrics.c.name, metrics.c.time))
        if run_ids is not None:
            ids = [run_ids] if isinstance(run_ids, str) else list(run_ids)
            stmt = stmt.where(metrics.c.run_id.in_([self._resolve_run_id(r) if len(r) < 16 else r for r in ids]))
        if names is not None:
            stmt = stmt.where(metrics.c.name.in_([names] if isinstance(names, str) else list(names)))
        return self._frame(stmt, "reading metrics")

    def artefacts(self, run_id: str) -> pd.DataFrame:
        """The artefacts of a run (id or unique prefix): path, kind, sha256, size_bytes."""
        art = self._table("artefacts")
        stmt = (select(art.c.path, art.c.kind, art.c.sha256, art.c.size_bytes)
                .where(art.c.run_id == self._resolve_run_id(run_id)).order_by(art.c.kind, art.c.path))
        return self._frame(stmt, "reading artefacts")

    def claims(self, run_ids=None, claim_ids=None, profile: str | None = None) -> pd.DataFrame:
        """Recorded claim verdicts, with ``details`` decoded from JSON."""
        claims = self._table("claims")
        stmt = select(*[c for c in claims.c if c.name != "id"]).order_by(claims.c.claim_id, claims.c.run_id)
        if run_ids is not None:
            stmt = stmt.where(claims.c.run_id.in_([run_ids] if isinstance(run_ids, str) else list(run_ids)))
        if claim_ids is not None:
            stmt = stmt.where(claims.c.claim_id.in_([claim_ids] if isinstance(claim_ids, str) else list(claim_ids)))
        if profile is not None:
            stmt = stmt.where(claims.c.profile == profile)
        frame = self._frame(stmt, "reading claims")
        frame["details"] = [json.loads(s) if isinstance(s, str) else None for s in frame.pop("details_json")]
        return frame

    def run(self, key: str, profile: str | None = None) -> dict:
        """One run as a dict (config, health and record decoded), by run id, unique id prefix or case id.

        A case id gives its latest run in ``profile`` (needed when the case ran in several profiles).
        """
        runs = self._table("runs")
        run_id = self._resolve_key(key, profile)
        with self._read("reading a run") as conn:
            row = conn.execute(select(runs).where(runs.c.run_id == run_id)).mappings().one()
        return _decode_run(dict(row))

    def latest_run(self, case_id: str, profile: str) -> dict | None:
        """The most recently started run of a case in a profile, or None."""
        run_id = self._latest_run_id(case_id, profile)
        return None if run_id is None else self.run(run_id)

    def query(self, sql: str) -> pd.DataFrame:
        """Run one read-only SQL statement (SELECT or WITH) and return its rows.

        Anything else is refused before it reaches the database, and the statement runs in a
        read-only transaction that is rolled back, so a write hidden inside a WITH fails too.
        """
        if not isinstance(sql, str) or not _READ_ONLY_SQL.match(sql):
            head = (sql.strip().split() or ["(empty)"])[0] if isinstance(sql, str) else repr(sql)
            raise DatabaseError(f"query is read-only: it runs a SELECT or WITH statement, not {head!r}; "
                                "the database changes only through ingest_run and record_claims")
        with self._read("query") as conn:
            sqlite = conn.dialect.name == "sqlite"
            conn.exec_driver_sql("PRAGMA query_only = ON" if sqlite else "SET TRANSACTION READ ONLY")
            try:
                # no_parameters: the text goes to the driver as is (a ':' or '%' is not a placeholder).
                return _to_frame(conn.execution_options(no_parameters=True).exec_driver_sql(sql))
            except sa_exc.DBAPIError as exc:
                if _is_read_only_error(exc):
                    raise DatabaseError(f"query is read-only: the statement tried to write ({exc.orig}); "
                                        "the database changes only through ingest_run and record_claims") from exc
                raise
            finally:
                conn.rollback()
                if sqlite:  # the flag belongs to the pooled connection, not the transaction
                    conn.exec_driver_sql("PRAGMA query_only = OFF")
                    conn.rollback()

    # -- run lookup ------------------------------------------------------------------------------------
    def _resolve_run_id(self, key: str) -> str:
        """A full run id from a full id or a unique prefix."""
        runs = self._table("runs")
        if not isinstance(key, str) or not _RUN_ID_PREFIX.match(key):
            raise RunNotFound(f"{key!r} is not a run id (4 to 16 hex digits) in {self.where}")
        with self._read("looking up a run") as conn:
            ids = conn.execute(select(runs.c.run_id).where(runs.c.run_id.like(f"{key}%")).limit(10)).scalars().all()
        if len(ids) == 1:
            return ids[0]
        if not ids:
            raise RunNotFound(f"no run {key} in {self.where}")
        raise DatabaseError(f"run id prefix {key} is ambiguous in {self.where}: {', '.join(ids)}")

    def _resolve_key(self, key: str, profile: str | None) -> str:
        """A run id from a run id or prefix, else from a case id (its latest run)."""
        if _RUN_ID_PREFIX.match(key):
            try:
                return self._resolve_run_id(key)
            except RunNotFound:
                pass  # a case id can look like hex; try it as one
        if profile is None:
            profiles = self._profiles_of(key)
            if len(profiles) > 1:
                raise DatabaseError(f"case {key} has runs in the profiles {', '.join(profiles)}: name one")
            profile = profiles[0] if profiles else None
        run_id = self._latest_run_id(key, profile) if profile else None
        if run_id is None:
            where = f" in profile {profile}" if profile else ""
            raise RunNotFound(f"no run with id or case id {key!r}{where} in {self.where}")
        return run_id

    def _profiles_of(self, case_id: str) -> list[str]:
        runs = self._table("runs")
        with self._read("looking up a case") as conn:
            return conn.execute(select(runs.c.profile).where(runs.c.case_id == case_id).distinct()
                                .order_by(runs.c.profile)).scalars().all()

    def _latest_run_id(self, case_id: str, profile: str) -> str | None:
        runs = self._table("runs")
        stmt = (select(runs.c.run_id).where(runs.c.case_id == case_id, runs.c.profile == profile)
                .order_by(runs.c.started.is_(None), runs.c.started.desc(), runs.c.ingested.desc()).limit(1))
        with self._read("looking up a case") as conn:
            return conn.execute(stmt).scalar()


def connect(url: str | None = None, *, timeout_s: float | None = None, create: bool = True,
            migrate_to: int | None = None) -> ResultsDB:
    """Open (and create and migrate) the results database.

    ``url``: a SQLAlchemy URL; default ``$LMCB_DB_URL``, else ``sqlite:///results/lmcb.sqlite``
    relative to the working directory (its folder is created). ``timeout_s``: how long a writer
    waits for a lock held by another (default ``$LMCB_DB_TIMEOUT`` or 30 s) before
    ``DatabaseLocked``. ``create=False`` refuses a SQLite file that does not exist yet.
    ``migrate_to`` stops the migrations at that version (tests of the migration path).
    """
    return ResultsDB(url, timeout_s=timeout_s, create=create, migrate_to=migrate_to)
