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

The package, one job to a module (this file re-exports the names other code imports):

    errors.py      DatabaseError and its kinds (DatabaseLocked, RunDirError, RunNotFound)
    identity.py    run_id_of, canonical_json, parse_code_version: the identity of a run
    rundir.py      read_run_dir: a run directory read and checked, no database involved
    schema.py      MIGRATIONS, SCHEMA_VERSION: the tables, one frozen migration per version
    connection.py  the URL, the SQLite/PostgreSQL engine hooks, driver errors
    rows.py        upsert and replace of an ingest, claim rows, frames of results
    results.py     ResultsDB and connect(): transactions, ingest, claims, reads, run lookup
    run_record.py  loop_cost, integration_changes: what the study reads off a run record
"""

from __future__ import annotations

from .connection import DEFAULT_TIMEOUT_S, DEFAULT_URL, ENV_TIMEOUT, ENV_URL, _resolve_url
from .errors import DatabaseError, DatabaseLocked, RunDirError, RunNotFound
from .identity import canonical_json, parse_code_version, run_id_of
from .results import ResultsDB, connect
from .rows import VERDICTS, _replace_rows
from .run_record import integration_changes, loop_cost
from .rundir import PROFILE_METRICS, RATE_COLUMNS, RUN_FILES, STATUSES, RunBundle, read_run_dir
from .schema import MIGRATIONS, SCHEMA_VERSION, Migration

__all__ = ["DEFAULT_TIMEOUT_S", "DEFAULT_URL", "ENV_TIMEOUT", "ENV_URL", "MIGRATIONS", "PROFILE_METRICS",
           "RATE_COLUMNS", "RUN_FILES", "SCHEMA_VERSION", "STATUSES", "VERDICTS", "DatabaseError", "DatabaseLocked",
           "Migration", "ResultsDB", "RunBundle", "RunDirError", "RunNotFound", "canonical_json", "connect",
           "integration_changes", "loop_cost", "parse_code_version", "read_run_dir", "run_id_of"]
# _resolve_url and _replace_rows stay reachable as lmcb.analysis.db._*, where the tests have always found them.
