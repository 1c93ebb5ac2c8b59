"""The results database of the study: runs, their metrics and artefacts, and the claims verdicts.

SQLite by default (one file, ``results/lmcb.sqlite``), PostgreSQL through a URL (``LMCB_DB_URL``
or ``connect(url)``), one code path through SQLAlchemy Core. Layout and conventions:
``docs/database.md``.

    db = connect()                                 # creates the file and applies pending migrations
    run_id = db.ingest_run("results/smoke/<case_id>", profile="smoke",
                           artefacts=[("results/smoke/<case_id>/xy_rho.png", "figure")])
    db.runs(profile="smoke")                       # pandas DataFrames
    db.metrics([run_id], names=["disc_n", "accreted_rate"])
    db.query("SELECT case_id, wall_s FROM runs ORDER BY wall_s DESC")

A run is keyed by ``run_id_of(config, code_version)``, a content hash of its resolved config and
code version: editing a case's parameters (or the code) makes a new run rather than silently
reusing the old one, and re-ingesting the same run replaces its metrics and artefacts in one
transaction. A database locked by another writer raises ``DatabaseLocked`` after a busy wait and
writes nothing, so no completed result is lost: the run directory is untouched and the ingest can
simply be repeated.
"""
from __future__ import annotations

import csv
import hashlib
import json
import logging
import math
import os
import re
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

import pandas as pd
from sqlalchemy import (BigInteger, Boolean, CheckConstraint, Column, Float, ForeignKey, Index, Integer,
                        MetaData, PrimaryKeyConstraint, String, Table, Text, create_engine, delete, event,
                        func, inspect, insert, select, text, update)
from sqlalchemy import exc as sa_exc
from sqlalchemy.engine import Connection, Engine, make_url

log = logging.getLogger(__name__)

ENV_URL = "LMCB_DB_URL"
ENV_TIMEOUT = "LMCB_DB_TIMEOUT"
DEFAULT_URL = "sqlite:///results/lmcb.sqlite"
DEFAULT_TIMEOUT_S = 30.0

STATUSES = ("completed", "failed", "interrupted", "running")
VERDICTS = ("holds", "fails", "inconclusive")
RATE_COLUMNS = ["time", "n_domain", "injected", "accreted", "lost"]
#: Disc diagnostics taken from ``profiles.nc`` (SPEC §8), each a data variable over ``time``.
PROFILE_METRICS = ("disc_n", "disc_radius", "disc_thickness", "torus_peak")
#: Standard files of a run directory and the artefact kind they are stored under.
RUN_FILES = {"record.json": "record", "rates.csv": "rates", "profiles.nc": "profiles"}


# -- errors --------------------------------------------------------------------------------------------
class DatabaseError(Exception):
    """Any failure of the results database, with a message meant for the user."""


class DatabaseLocked(DatabaseError):
    """Another writer held the database for longer than the busy timeout; nothing was written."""


class RunDirError(DatabaseError, ValueError):
    """A run directory (or an artefact) that cannot be ingested: missing, corrupt or inconsistent."""


class RunNotFound(DatabaseError, LookupError):
    """No run matches a run id, id prefix or case id."""


# -- identity of a run ---------------------------------------------------------------------------------
def canonical_json(obj) -> str:
    """JSON with sorted keys and no whitespace: the same value always gives the same text."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True)


def run_id_of(config: dict, code_version: str) -> str:
    """The run id: the first 16 hex digits of sha256 of canonical JSON of ``{code_version, config}``."""
    payload = canonical_json({"code_version": code_version, "config": config})
    return hashlib.sha256(payload.encode()).hexdigest()[:16]


_CODE_VERSION = re.compile(r"^(?P<package>[^+]+)(?:\+g(?P<commit>[0-9a-fA-F]+)(?P<dirty>\.dirty)?)?$")


def parse_code_version(code_version: str) -> dict:
    """Split ``0.1.0+g338a134abcd.dirty`` into package version, git commit and dirty flag.

    The commit and flag are None when the version carries no git state (an install without git).
    """
    m = _CODE_VERSION.match(code_version or "")
    if not m:
        return {"package_version": code_version, "git_commit": None, "git_dirty": None}
    commit = m["commit"]
    return {"package_version": m["package"], "git_commit": commit,
            "git_dirty": None if commit is None else bool(m["dirty"])}


# -- reading a run directory (no database involved) ----------------------------------------------------
@dataclass
class RunBundle:
    """Everything one ingest writes, read and checked before any transaction opens."""

    run_id: str
    run: dict
    metrics: list[dict] = field(default_factory=list)
    artefacts: list[dict] = field(default_factory=list)


def read_run_dir(run_dir, profile: str, artefacts=()) -> RunBundle:
    """Read ``record.json``, ``rates.csv``, ``profiles.nc`` and hash the artefacts of a run directory.

    ``artefacts`` is an iterable of ``(path, kind)`` pairs or a mapping ``{path: kind}``. Raises
    ``RunDirError`` naming the file when anything is missing or unreadable, so that a bad input
    fails before the database is touched.
    """
    run_dir = Path(run_dir)
    if not isinstance(profile, str) or not profile:
        raise RunDirError(f"ingest of {run_dir}: a profile name is required (e.g. smoke, quick, paper)")
    if not run_dir.is_dir():
        raise RunDirError(f"{run_dir} is not a directory (expected a run directory written by `lmcb run`)")
    record = _read_record(run_dir / "record.json")
    run_id = run_id_of(record["config"], record["code_version"])
    metrics = (_rate_metrics(run_dir / "rates.csv") + _profile_metrics(run_dir / "profiles.nc")
               + _record_metrics(record))
    # One value per (name, time), the last one winning, as the primary key demands; NaN (e.g. the
    # radius of a disc that is not there) is stored as NULL, as SQLite would do anyway.
    metrics = [{**m, "value": None if math.isnan(m["value"]) else m["value"]}
               for m in {(m["name"], m["time"]): m for m in metrics}.values()]
    files = {}
    for name, kind in RUN_FILES.items():
        if (run_dir / name).is_file():
            files[(run_dir / name).resolve()] = kind
    for path, kind in (artefacts.items() if isinstance(artefacts, Mapping) else artefacts):
        files[Path(path).resolve()] = kind  # the caller's kind wins over the standard one
    rows = [_artefact_row(path, kind) for path, kind in files.items()]
    return RunBundle(run_id, _run_row(record, run_id, profile, run_dir), metrics, rows)


def _read_record(path: Path) -> dict:
    """The parsed ``record.json``, checked for the keys the database needs."""
    try:
        record = json.loads(path.read_text())
    except FileNotFoundError:
        raise RunDirError(f"{path} does not exist: is {path.parent} a run directory written by `lmcb run`?") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunDirError(f"{path} cannot be read as JSON ({exc}): the file is corrupt or still being written") from exc
    if not isinstance(record, dict):
        raise RunDirError(f"{path} holds a {type(record).__name__}, not a run record (a JSON object)")
    missing = [k for k in ("case_id", "config", "status", "code_version") if k not in record]
    if missing:
        raise RunDirError(f"{path} lacks the key(s) {', '.join(missing)} of a run record")
    if not isinstance(record["config"], dict):
        raise RunDirError(f"{path}: 'config' must be the resolved scene (a JSON object)")
    if record["status"] not in STATUSES:
        raise RunDirError(f"{path}: status {record['status']!r} is not one of {', '.join(STATUSES)}")
    return record


def _rate_metrics(path: Path) -> list[dict]:
    """``n_domain`` at each row of ``rates.csv`` and the injected/accreted/lost rates at each interval end.

    A rate is the difference of the cumulative counts over the interval divided by its length, in
    particles per unit (code) time. A missing file gives no metrics: a run that failed early has none.
    """
    if not path.is_file():
        return []
    try:
        with path.open(newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header != RATE_COLUMNS:
                raise RunDirError(f"{path}: header {header} is not {','.join(RATE_COLUMNS)}")
            rows = [[float(x) for x in row] for row in reader if row]
    except (OSError, UnicodeDecodeError) as exc:
        raise RunDirError(f"{path} cannot be read ({exc})") from exc
    except ValueError as exc:
        if isinstance(exc, RunDirError):
            raise
        raise RunDirError(f"{path}: a row is not {len(RATE_COLUMNS)} numbers ({exc})") from exc
    if any(len(r) != len(RATE_COLUMNS) for r in rows):
        raise RunDirError(f"{path}: every row must have {len(RATE_COLUMNS)} values")
    metrics = [{"name": "n_domain", "time": r[0], "value": r[1]} for r in rows]
    for prev, cur in zip(rows, rows[1:]):
        dt = cur[0] - prev[0]
        if not dt > 0:
            raise RunDirError(f"{path}: times must increase (t = {prev[0]:g} then {cur[0]:g})")
        for col, name in ((2, "injected_rate"), (3, "accreted_rate"), (4, "lost_rate")):
            metrics.append({"name": name, "time": cur[0], "value": (cur[col] - prev[col]) / dt})
    return metrics


def _profile_metrics(path: Path) -> list[dict]:
    """The disc diagnostics of ``profiles.nc`` found among ``PROFILE_METRICS``; none if the file is absent."""
    if not path.is_file():
        return []
    import xarray as xr  # lazily: a second of import time that only this needs

    try:
        # decode_times=False: simulation time is a plain number, never a calendar date.
        with xr.open_dataset(path, decode_times=False) as ds:
            present = [name for name in PROFILE_METRICS if name in ds.data_vars]
            if present and "time" not in ds.coords:
                raise RunDirError(f"{path} has no 'time' coordinate for {', '.join(present)}")
            metrics = []
            for name in present:
                var = ds[name]
                if var.dims != ("time",):
                    log.warning("%s: %s has dimensions %s, not (time,): not ingested", path, name, var.dims)
                    continue
                metrics += [{"name": name, "time": float(t), "value": float(v)}
                            for t, v in zip(var["time"].values, var.values)]
    except RunDirError:
        raise
    except (OSError, ValueError, RuntimeError) as exc:
        raise RunDirError(f"{path} cannot be read as netCDF ({exc})") from exc
    return metrics


def _record_metrics(record: dict) -> list[dict]:
    """The final energy error of the record's health counters, at the time the run reached."""
    err, t = (record.get("health") or {}).get("energy_error"), record.get("t_reached")
    if err is None or t is None:
        return []
    return [{"name": "energy_error", "time": float(t), "value": float(err)}]


def _artefact_row(path: Path, kind: str) -> dict:
    """Path (as stored), kind, sha256 and size of one artefact file."""
    if not isinstance(kind, str) or not kind:
        raise RunDirError(f"artefact {path}: the kind must be a non-empty string, not {kind!r}")
    if not path.is_file():
        raise RunDirError(f"artefact {path} (kind {kind!r}) does not exist; nothing was ingested")
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return {"path": _stored_path(path), "kind": kind, "sha256": digest.hexdigest(), "size_bytes": path.stat().st_size}


def _stored_path(path: Path) -> str:
    """Relative to the working directory (the project root, where the pipeline runs) when inside it."""
    path = Path(path).resolve()
    try:
        return path.relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return path.as_posix()


def _run_row(record: dict, run_id: str, profile: str, run_dir: Path) -> dict:
    """The ``runs`` row of a record: scalar columns for querying, the full record as JSON beside them."""
    health = record.get("health") or {}
    where = run_dir / "record.json"
    row = {"run_id": run_id, "case_id": str(record["case_id"]), "profile": profile, "status": record["status"],
           "error": record.get("error"), "code_version": record["code_version"],
           **parse_code_version(record["code_version"]),
           "host": record.get("host"), "started": _utc(record.get("started")), "finished": _utc(record.get("finished")),
           "run_dir": _stored_path(run_dir), "config_json": canonical_json(record["config"]),
           "health_json": json.dumps(health, sort_keys=True), "record_json": json.dumps(record, sort_keys=True)}
    for key in ("t_end", "t_reached", "wall_s", "cpu_s", "compile_s"):
        row[key] = _number(record.get(key), float, where, key)
    for key in ("steps", "particle_steps", "n_final"):
        row[key] = _number(record.get(key), int, where, key)
    for key in ("min_density", "min_internal_energy", "energy_error", "momentum_error"):
        row[key] = _number(health.get(key), float, where, f"health.{key}")
    row["nonfinite_events"] = _number(health.get("nonfinite_events"), int, where, "health.nonfinite_events")
    return row


def _number(value, cast, where: Path, key: str):
    """``cast(value)``, with None for missing and NaN (stored as NULL on every backend alike)."""
    if value is None:
        return None
    try:
        value = cast(value)
    except (TypeError, ValueError):
        raise RunDirError(f"{where}: {key} = {value!r} is not a number") from None
    return None if isinstance(value, float) and math.isnan(value) else value


def _utc(stamp: str | None) -> str | None:
    """A record's time stamp (``2026-12-15T20:11:41+0000``) as ISO-8601 UTC, so that text order is time order."""
    if not stamp:
        return None
    for parse in (datetime.fromisoformat, lambda s: datetime.strptime(s, "%Y-%m-%dT%H:%M:%S%z")):
        try:
            t = parse(stamp)
        except (TypeError, ValueError):
            continue
        return (t if t.tzinfo else t.replace(tzinfo=timezone.utc)).astimezone(timezone.utc).isoformat()
    return str(stamp)  # unknown format: kept as written rather than refused


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


# -- schema and migrations -----------------------------------------------------------------------------
# Each migration owns its DDL, frozen as it was at that version: later versions alter tables with
# their own steps instead of editing these, so every database walks the same path to the same schema.
# Queries use the tables reflected from the database after migrating.
@dataclass(frozen=True)
class Migration:
    version: int
    description: str
    apply: Callable[[Connection], None]


def _v1_runs_metrics_artefacts(conn: Connection) -> None:
    md = MetaData()
    Table("runs", md,
          Column("run_id", String(16), primary_key=True),
          Column("case_id", String(200), nullable=False),
          Column("profile", String(50), nullable=False),
          Column("status", String(20), nullable=False),
          Column("error", Text),
          Column("code_version", String(100), nullable=False),
          Column("package_version", String(50)),
          Column("git_commit", String(40)),
          Column("git_dirty", Boolean),
          Column("host", String(200)),
          Column("started", String(40)),
          Column("finished", String(40)),
          Column("t_end", Float),
          Column("t_reached", Float),
          Column("steps", BigInteger),
          Column("particle_steps", BigInteger),
          Column("n_final", BigInteger),
          Column("wall_s", Float),
          Column("cpu_s", Float),
          Column("compile_s", Float),
          Column("nonfinite_events", Integer),
          Column("min_density", Float),
          Column("min_internal_energy", Float),
          Column("energy_error", Float),
          Column("momentum_error", Float),
          Column("run_dir", String(1000)),
          Column("config_json", Text, nullable=False),
          Column("health_json", Text),
          Column("record_json", Text, nullable=False),
          Column("first_ingested", String(40), nullable=False),
          Column("ingested", String(40), nullable=False),
          CheckConstraint("status IN ('completed', 'failed', 'interrupted', 'running')", name="runs_status"),
          Index("runs_case_profile", "case_id", "profile"))
    Table("metrics", md,
          Column("run_id", String(16), ForeignKey("runs.run_id", ondelete="CASCADE"), nullable=False),
          Column("name", String(50), nullable=False),
          Column("time", Float, nullable=False),
          Column("value", Float),
          PrimaryKeyConstraint("run_id", "name", "time", name="metrics_pk"),
          Index("metrics_name", "name"))
    Table("artefacts", md,
          Column("run_id", String(16), ForeignKey("runs.run_id", ondelete="CASCADE"), nullable=False),
          Column("path", String(1000), nullable=False),
          Column("kind", String(50), nullable=False),
          Column("sha256", String(64), nullable=False),
          Column("size_bytes", BigInteger, nullable=False),
          PrimaryKeyConstraint("run_id", "path", name="artefacts_pk"))
    md.create_all(conn)


def _v2_claims(conn: Connection) -> None:
    md = MetaData()
    Table("runs", md, Column("run_id", String(16), primary_key=True))  # only for the foreign key
    Table("claims", md,
          Column("id", Integer, primary_key=True, autoincrement=True),
          # NULL for a claim over several runs (a ratio of two cases), which then names its profile.
          Column("run_id", String(16), ForeignKey("runs.run_id", ondelete="CASCADE")),
          Column("profile", String(50)),
          Column("claim_id", String(20), nullable=False),
          Column("metric", String(200)),
          Column("value", Float),
          Column("threshold", Float),
          Column("verdict", String(20), nullable=False),
          Column("details_json", Text),
          Column("recorded", String(40), nullable=False),
          CheckConstraint("verdict IN ('holds', 'fails', 'inconclusive')", name="claims_verdict"),
          Index("claims_claim_id", "claim_id"),
          Index("claims_run_id", "run_id"))
    md.tables["claims"].create(conn)


MIGRATIONS = (
    Migration(1, "runs, metrics and artefacts", _v1_runs_metrics_artefacts),
    Migration(2, "claims (verdicts of the paper's claims, SPEC §11)", _v2_claims),
)
SCHEMA_VERSION = MIGRATIONS[-1].version

_VERSION_TABLE = Table("schema_version", MetaData(),
                       Column("version", Integer, primary_key=True, autoincrement=False),
                       Column("description", String(200), nullable=False),
                       Column("applied", String(40), nullable=False))
_TABLES = ("runs", "metrics", "artefacts", "claims", "schema_version")


def _stored_version(conn: Connection) -> int:
    """The highest applied migration, 0 for an empty database."""
    if not inspect(conn).has_table("schema_version"):
        return 0
    return conn.execute(select(func.max(_VERSION_TABLE.c.version))).scalar() or 0


# -- engine set-up -------------------------------------------------------------------------------------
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


# -- the database --------------------------------------------------------------------------------------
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


# -- helpers of the writes ------------------------------------------------------------------------------
def _upsert(conn: Connection, table: Table, row: dict, key: tuple, keep: tuple = ()) -> None:
    """Insert ``row`` or update the row with the same ``key``, leaving the ``keep`` columns as they were."""
    changes = {c: v for c, v in row.items() if c not in key and c not in keep}
    if conn.dialect.name in ("sqlite", "postgresql"):
        if conn.dialect.name == "sqlite":
            from sqlalchemy.dialects.sqlite import insert as dialect_insert
        else:
            from sqlalchemy.dialects.postgresql import insert as dialect_insert
        stmt = dialect_insert(table).values(row)
        conn.execute(stmt.on_conflict_do_update(index_elements=list(key),
                                                set_={c: stmt.excluded[c] for c in changes}))
        return
    # Other backends: update-or-insert inside the caller's transaction.
    where = [table.c[k] == row[k] for k in key]
    if conn.execute(update(table).where(*where).values(changes)).rowcount == 0:
        conn.execute(insert(table).values(row))


def _replace_rows(conn: Connection, table: Table, run_id: str, rows: list[dict]) -> None:
    """Replace the rows of one run in a child table (metrics, artefacts): delete, then insert all."""
    conn.execute(delete(table).where(table.c.run_id == run_id))
    if rows:
        conn.execute(insert(table), [{**r, "run_id": run_id} for r in rows])


def _claim_row(row: dict, run_id: str | None, profile: str | None) -> dict:
    """A ``claims`` row from a caller's dict, checked."""
    if not isinstance(row, Mapping) or not row.get("claim_id"):
        raise ValueError(f"a claim row needs a claim_id: {row!r}")
    if row.get("verdict") not in VERDICTS:
        raise ValueError(f"claim {row['claim_id']}: verdict {row.get('verdict')!r} is not one of {', '.join(VERDICTS)}")
    if run_id is None and not profile:
        raise ValueError(f"claim {row['claim_id']}: a claim without a run needs a profile")
    details = row.get("details")
    if details is None and row.get("details_json") is not None:
        details = json.loads(row["details_json"])
    value, threshold = row.get("value"), row.get("threshold")
    return {"run_id": run_id, "profile": profile, "claim_id": str(row["claim_id"]), "metric": row.get("metric"),
            "value": None if value is None or math.isnan(float(value)) else float(value),
            "threshold": None if threshold is None else float(threshold), "verdict": row["verdict"],
            "details_json": None if details is None else json.dumps(details, sort_keys=True, default=str),
            "recorded": _now()}


def _to_frame(result) -> pd.DataFrame:
    """A DataFrame of a SQLAlchemy result, with the result's column names even when it has no rows."""
    if not result.returns_rows:
        return pd.DataFrame()
    columns = list(result.keys())
    return pd.DataFrame([tuple(r) for r in result.fetchall()], columns=columns)


def loop_cost(run: dict) -> tuple[float, int]:
    """(loop seconds, particle-steps they cover) of a record or a ``runs`` row: ``wall_s - compile_s``
    over the particle-steps since the record's ``timed_from`` (its start, or the resume from a checkpoint
    older than the timings it carries). A resumed record without ``timed_from`` (written before records
    kept the earlier legs' time) timed its last leg only, whose particle-steps it does not say: 0."""
    record = run.get("record") or run
    loop = float(run.get("wall_s") or 0.0) - float(run.get("compile_s") or 0.0)
    start = record.get("timed_from")
    if start is None and record.get("resumed_from"):
        return loop, 0
    return loop, int(run.get("particle_steps") or 0) - int((start or {}).get("particle_steps") or 0)


def integration_changes(case: str, record: dict) -> list[str]:
    """One phrase per change of time integration on a resume (record.json's ``integration_changes``):
    the claims note and the README's generated block say a mixed run is mixed, in the same words."""
    return [f"{case} was run with {c['key']} = {c['from']} to t = {c['t']:.4g}, then {c['to']}"
            for c in record.get("integration_changes") or ()]


def _decode_run(row: dict) -> dict:
    """A ``runs`` row with its JSON columns as ``config``, ``health`` and ``record`` dicts."""
    for col, name in (("config_json", "config"), ("health_json", "health"), ("record_json", "record")):
        raw = row.pop(col, None)
        row[name] = json.loads(raw) if raw else None
    return row
