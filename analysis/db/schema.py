"""The schema of the results database as a list of migrations, and the version a database stores.

Layout of the tables: ``docs/database.md``.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from sqlalchemy import (BigInteger, Boolean, CheckConstraint, Column, Float, ForeignKey, Index, Integer,
                        MetaData, PrimaryKeyConstraint, String, Table, Text, func, inspect, select)
from sqlalchemy.engine import Connection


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
