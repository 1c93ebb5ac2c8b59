"""Rows in and out of the tables: the upsert and replace of an ingest, claim rows, frames of results."""
from __future__ import annotations

import json
import math
from collections.abc import Mapping
from datetime import datetime, timezone

import pandas as pd
from sqlalchemy import Table, delete, insert, update
from sqlalchemy.engine import Connection

VERDICTS = ("holds", "fails", "inconclusive")


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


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


def _decode_run(row: dict) -> dict:
    """A ``runs`` row with its JSON columns as ``config``, ``health`` and ``record`` dicts."""
    for col, name in (("config_json", "config"), ("health_json", "health"), ("record_json", "record")):
        raw = row.pop(col, None)
        row[name] = json.loads(raw) if raw else None
    return row
