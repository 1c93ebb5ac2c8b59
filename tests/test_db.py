"""The results database (analysis/db/, lmcb/cli/db.py) on fake run directories: no engine runs.

Each run directory holds a record.json and a rates.csv as `lmcb run` writes them, and a small
profiles.nc written with xarray. PostgreSQL is exercised only when LMCB_TEST_PG_URL names a server.
"""
from __future__ import annotations

import argparse
import copy
import hashlib
import json
import os
import sqlite3
import uuid

import numpy as np
import pandas as pd
import pytest

from lmcb.analysis import db as dbm
from lmcb.analysis.db import DatabaseError, DatabaseLocked, RunDirError, RunNotFound, connect, run_id_of
from lmcb.cli.db import add_parser

CASE = "erf-const-av-g1.1-inviscid"
CODE_VERSION = "0.1.0+g338a134abcd.dirty"
# Cumulative counts; the rates at t = 1 and t = 3 are worked out by hand in test_rate_metrics.
RATES = [(0.0, 0, 0, 0, 0), (1.0, 8, 10, 2, 0), (3.0, 32, 40, 2, 6)]


def _record(case_id=CASE, t_end=3.0, status="completed", code_version=CODE_VERSION):
    config = {"name": case_id, "dimension": 3, "time": {"t_start": 0.0, "t_end": t_end},
              "kernel": {"name": case_id.split("-")[0]}, "eos": {"gamma": 1.1}}
    return {"case_id": case_id, "config": config, "status": status, "error": None, "t_end": t_end,
            "t_reached": t_end, "steps": 120, "particle_steps": 36000, "wall_s": 2.5, "cpu_s": 2.4,
            "compile_s": 0.5, "code_version": code_version, "host": "testhost",
            "started": "2026-12-15T20:11:41+0000", "finished": "2026-12-15T20:11:44+0000",
            "health": {"nonfinite_events": 0, "min_density": 0.02, "min_internal_energy": 1e-4,
                       "energy_error": 2.5e-3, "momentum_error": None},
            "units": {"length_cm": 1.0, "mass_g": 1.0, "time_s": 1.0}, "accounting": {}, "n_final": 32}


def make_run_dir(root, case_id=CASE, profile="smoke", record=None, rates=RATES, profiles=True):
    """A run directory results/<profile>/<case_id>/ as `lmcb run` (and the reduction) leave it."""
    run_dir = root / "results" / profile / case_id
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "record.json").write_text(json.dumps(record or _record(case_id), indent=2))
    lines = ["time,n_domain,injected,accreted,lost"] + [",".join(map(str, r)) for r in rates]
    (run_dir / "rates.csv").write_text("\n".join(lines) + "\n")
    if profiles:
        import xarray as xr

        t = np.array([1.0, 2.0, 3.0])
        xr.Dataset({"disc_n": ("time", [5.0, 12.0, 20.0]), "disc_radius": ("time", [np.nan, 0.2, 0.25]),
                    "disc_thickness": ("time", [0.05, 0.06, 0.07]), "torus_peak": ("time", [0.08, 0.09, 0.09]),
                    "rho_mean": (("time", "r"), np.ones((3, 4)))},  # not a metric: left out
                   coords={"time": t, "r": np.arange(4.0)}).to_netcdf(run_dir / "profiles.nc")
    return run_dir


def rewrite_record(run_dir, **changes):
    record = json.loads((run_dir / "record.json").read_text())
    for key, value in changes.items():
        record[key] = value
    (run_dir / "record.json").write_text(json.dumps(record))
    return record


@pytest.fixture
def url(tmp_path):
    return f"sqlite:///{tmp_path / 'lmcb.sqlite'}"


@pytest.fixture
def db(url):
    with connect(url) as handle:
        yield handle


def _count(db, table):
    return int(db.query(f"SELECT count(*) AS n FROM {table}")["n"][0])


# -- schema and migrations -------------------------------------------------------------------------------
def test_schema_created_and_version_recorded(tmp_path, db):
    assert db.schema_version == dbm.SCHEMA_VERSION == 2
    with sqlite3.connect(tmp_path / "lmcb.sqlite") as raw:
        tables = {r[0] for r in raw.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        versions = [r[0] for r in raw.execute("SELECT version FROM schema_version ORDER BY version")]
        journal = raw.execute("PRAGMA journal_mode").fetchone()[0]
    assert {"runs", "metrics", "artefacts", "claims", "schema_version"} <= tables
    assert versions == [1, 2]
    assert journal == "wal"


def test_migration_v1_to_v2_keeps_data(tmp_path, url):
    run_dir = make_run_dir(tmp_path)
    with connect(url, migrate_to=1) as v1:
        assert v1.schema_version == 1
        run_id = v1.ingest_run(run_dir, profile="smoke")
        n_metrics = _count(v1, "metrics")
        with pytest.raises(DatabaseError, match="claims"):
            v1.claims()
    with connect(url) as v2:
        assert v2.schema_version == 2
        assert list(v2.runs()["run_id"]) == [run_id]
        assert _count(v2, "metrics") == n_metrics
        v2.record_claims(run_id, [{"claim_id": "C5", "metric": "disc radius", "value": 0.25, "verdict": "holds"}])
        assert list(v2.claims()["claim_id"]) == ["C5"]
    with connect(url) as again:  # nothing left to apply: a no-op
        assert again.schema_version == 2


def test_newer_schema_is_refused(tmp_path, url):
    connect(url).close()
    with sqlite3.connect(tmp_path / "lmcb.sqlite") as raw:
        raw.execute("INSERT INTO schema_version VALUES (99, 'from the future', '2030-01-01')")
    with pytest.raises(DatabaseError, match="newer than this code"):
        connect(url)


def test_default_url_is_results_sqlite_in_cwd(tmp_path, monkeypatch):
    monkeypatch.delenv(dbm.ENV_URL, raising=False)
    monkeypatch.chdir(tmp_path)
    with connect() as handle:
        assert handle.path is not None
    assert (tmp_path / "results" / "lmcb.sqlite").is_file()
    monkeypatch.setenv(dbm.ENV_URL, f"sqlite:///{tmp_path / 'other.sqlite'}")
    connect().close()
    assert (tmp_path / "other.sqlite").is_file()


# -- identity and idempotence ------------------------------------------------------------------------------
def test_run_id_is_a_content_hash_of_config_and_code_version():
    record = _record()
    expected = hashlib.sha256(json.dumps({"code_version": CODE_VERSION, "config": record["config"]},
                                         sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:16]
    assert run_id_of(record["config"], CODE_VERSION) == expected
    shuffled = dict(reversed(list(record["config"].items())))
    assert run_id_of(shuffled, CODE_VERSION) == expected
    assert run_id_of(record["config"], "0.1.0+gdeadbeef") != expected


def test_ingest_twice_is_one_run(tmp_path, db):
    run_dir = make_run_dir(tmp_path)
    first = db.ingest_run(run_dir, profile="smoke")
    counts = _count(db, "metrics"), _count(db, "artefacts")
    stamp = db.run(first)["first_ingested"]
    assert db.ingest_run(run_dir, profile="smoke") == first
    assert len(db.runs()) == 1
    assert (_count(db, "metrics"), _count(db, "artefacts")) == counts
    assert db.run(first)["first_ingested"] == stamp


def test_changed_config_or_code_version_is_a_new_run(tmp_path, db):
    run_dir = make_run_dir(tmp_path)
    old = db.ingest_run(run_dir, profile="smoke")
    record = _record()
    record["config"]["time"]["t_end"] = 5.0
    rewrite_record(run_dir, config=record["config"])
    new = db.ingest_run(run_dir, profile="smoke")
    rewrite_record(run_dir, code_version="0.1.0+gfeedface0000")
    newer = db.ingest_run(run_dir, profile="smoke")
    assert len({old, new, newer}) == 3
    runs = db.runs()
    assert set(runs["run_id"]) == {old, new, newer}
    assert db.run(old)["config"]["time"]["t_end"] == 3.0  # the old row is left as it was
    assert db.metrics(old)["value"].size == db.metrics(new)["value"].size


def test_run_row_holds_provenance_and_health(tmp_path, db):
    run_id = db.ingest_run(make_run_dir(tmp_path), profile="smoke")
    run = db.run(run_id)
    assert (run["case_id"], run["profile"], run["status"], run["host"]) == (CASE, "smoke", "completed", "testhost")
    assert (run["package_version"], run["git_commit"], run["git_dirty"]) == ("0.1.0", "338a134abcd", True)
    assert run["started"] == "2026-12-15T20:11:41+00:00"
    assert (run["steps"], run["particle_steps"], run["wall_s"], run["cpu_s"]) == (120, 36000, 2.5, 2.4)
    assert run["energy_error"] == 2.5e-3 and run["momentum_error"] is None
    assert run["config"] == _record()["config"] and run["record"]["units"]["mass_g"] == 1.0


# -- metrics and artefacts ---------------------------------------------------------------------------------
def test_rate_metrics_are_differences_over_dt(tmp_path, db):
    run_id = db.ingest_run(make_run_dir(tmp_path), profile="smoke")
    m = db.metrics(run_id)
    series = {name: dict(zip(g["time"], g["value"])) for name, g in m.groupby("name")}
    assert series["n_domain"] == {0.0: 0, 1.0: 8, 3.0: 32}
    # (10 - 0) / 1, (40 - 10) / 2; (2 - 0) / 1, (2 - 2) / 2; (0 - 0) / 1, (6 - 0) / 2
    assert series["injected_rate"] == {1.0: 10.0, 3.0: 15.0}
    assert series["accreted_rate"] == {1.0: 2.0, 3.0: 0.0}
    assert series["lost_rate"] == {1.0: 0.0, 3.0: 3.0}
    assert series["energy_error"] == {3.0: 2.5e-3}


def test_profile_metrics_and_missing_profiles(tmp_path, db):
    with_nc = db.ingest_run(make_run_dir(tmp_path), profile="smoke")
    m = db.metrics(with_nc, names=["disc_n", "disc_radius", "disc_thickness", "torus_peak", "rho_mean"])
    assert sorted(set(m["name"])) == ["disc_n", "disc_radius", "disc_thickness", "torus_peak"]
    assert list(m[m["name"] == "disc_n"]["value"]) == [5.0, 12.0, 20.0]
    radius = m[m["name"] == "disc_radius"]["value"]  # NaN (no disc yet) is stored as NULL
    assert radius.isna().tolist() == [True, False, False] and radius.iloc[2] == 0.25
    without = db.ingest_run(make_run_dir(tmp_path, case_id="cubic-const-av-g1.1-inviscid", profiles=False),
                            profile="smoke")
    assert not db.metrics(without, names="disc_n").size
    assert "profiles" not in set(db.artefacts(without)["kind"])


def test_artefacts_carry_sha256_size_and_kind(tmp_path, db):
    run_dir = make_run_dir(tmp_path)
    figure = run_dir / "xy_rho.png"
    figure.write_bytes(b"\x89PNG fake figure")
    run_id = db.ingest_run(run_dir, profile="smoke", artefacts=[(figure, "figure")])
    art = db.artefacts(run_id).set_index("kind")
    assert set(art.index) == {"record", "rates", "profiles", "figure"}
    assert art.loc["figure", "sha256"] == hashlib.sha256(figure.read_bytes()).hexdigest()
    assert art.loc["figure", "size_bytes"] == figure.stat().st_size
    assert art.loc["figure", "path"].endswith("xy_rho.png")


# -- bad input and transactions ----------------------------------------------------------------------------
def test_missing_artefact_ingests_nothing(tmp_path, db):
    run_dir = make_run_dir(tmp_path)
    with pytest.raises(RunDirError, match="nope.png"):
        db.ingest_run(run_dir, profile="smoke", artefacts=[(run_dir / "nope.png", "figure")])
    assert db.runs().empty and _count(db, "metrics") == 0


def test_failure_midway_rolls_back_everything(tmp_path, db, monkeypatch):
    run_dir = make_run_dir(tmp_path)
    run_id = db.ingest_run(run_dir, profile="smoke")
    before = db.metrics(run_id)
    fresh = make_run_dir(tmp_path, case_id="gauss-const-av-g1.1-inviscid")
    real = dbm._replace_rows

    def failing(conn, table, rid, rows):  # the run row and the metrics are written, then this fails
        if table.name == "artefacts":
            raise RuntimeError("disk full (simulated)")
        real(conn, table, rid, rows)

    monkeypatch.setattr(dbm.results, "_replace_rows", failing)  # where ResultsDB.ingest_run finds it
    rewrite_record(run_dir, status="interrupted", steps=7)
    (run_dir / "rates.csv").write_text("time,n_domain,injected,accreted,lost\n0,0,0,0,0\n")
    with pytest.raises(RuntimeError):
        db.ingest_run(run_dir, profile="smoke")  # a re-ingest: the old row, metrics, artefacts stay
    with pytest.raises(RuntimeError):
        db.ingest_run(fresh, profile="smoke")  # a new run: no trace of it
    assert list(db.runs()["run_id"]) == [run_id]
    assert (db.run(run_id)["status"], db.run(run_id)["steps"]) == ("completed", 120)
    assert db.metrics(run_id).equals(before)
    assert _count(db, "artefacts") == 3


@pytest.mark.parametrize("content, message", [
    (None, "does not exist"),
    ("{ not json", "cannot be read as JSON"),
    ('{"case_id": "x"}', "lacks the key"),
])
def test_missing_or_corrupt_record_names_the_file(tmp_path, db, content, message):
    run_dir = tmp_path / "results" / "smoke" / CASE
    run_dir.mkdir(parents=True)
    if content is not None:
        (run_dir / "record.json").write_text(content)
    with pytest.raises(RunDirError, match=message) as info:
        db.ingest_run(run_dir, profile="smoke")
    assert isinstance(info.value, ValueError)
    assert str(run_dir / "record.json") in str(info.value)


def test_corrupt_rates_and_profiles_name_the_file(tmp_path, db):
    run_dir = make_run_dir(tmp_path)
    (run_dir / "profiles.nc").write_bytes(b"not netcdf")
    with pytest.raises(RunDirError, match="profiles.nc"):
        db.ingest_run(run_dir, profile="smoke")
    (run_dir / "profiles.nc").unlink()
    (run_dir / "rates.csv").write_text("t,n\n1,2\n")
    with pytest.raises(RunDirError, match="rates.csv"):
        db.ingest_run(run_dir, profile="smoke")
    assert db.runs().empty


def test_locked_database_raises_and_keeps_earlier_runs(tmp_path, url):
    path = tmp_path / "lmcb.sqlite"
    with connect(url) as first:
        kept = first.ingest_run(make_run_dir(tmp_path), profile="smoke")
    other = sqlite3.connect(path, timeout=0.1, isolation_level=None)  # another writer holding the lock
    other.execute("BEGIN EXCLUSIVE")
    try:
        with connect(url, timeout_s=0.2) as db:
            with pytest.raises(DatabaseLocked) as info:
                db.ingest_run(make_run_dir(tmp_path, case_id="cubic-const-av-g1.1-inviscid"), profile="smoke")
            assert isinstance(info.value, DatabaseError)
            assert str(path) in str(info.value) and "retry" in str(info.value)
            assert list(db.runs()["run_id"]) == [kept]  # readers still see every completed result
    finally:
        other.rollback()
        other.close()
    with connect(url) as db:
        db.ingest_run(make_run_dir(tmp_path, case_id="cubic-const-av-g1.1-inviscid"), profile="smoke")
        assert len(db.runs()) == 2


# -- reading -----------------------------------------------------------------------------------------------
def test_run_lookup_by_id_prefix_and_case(tmp_path, db):
    smoke = db.ingest_run(make_run_dir(tmp_path), profile="smoke")
    assert db.run(smoke)["run_id"] == db.run(smoke[:6])["run_id"] == db.run(CASE)["run_id"] == smoke
    record = _record()
    record["config"]["time"]["t_end"] = 50.0
    record["started"] = "2026-12-16T08:00:00+0000"
    quick = db.ingest_run(make_run_dir(tmp_path, profile="quick", record=record), profile="quick")
    with pytest.raises(DatabaseError, match="quick, smoke"):
        db.run(CASE)
    assert db.run(CASE, profile="quick")["run_id"] == quick
    assert db.latest_run(CASE, "smoke")["run_id"] == smoke
    assert db.latest_run(CASE, "paper") is None
    with pytest.raises(RunNotFound):
        db.run("no-such-case")
    with pytest.raises(RunNotFound):
        db.artefacts("ffffffff")


def test_latest_run_is_the_last_started(tmp_path, db):
    run_dir = make_run_dir(tmp_path)
    old = db.ingest_run(run_dir, profile="smoke")
    record = _record(t_end=4.0)
    record["started"] = "2026-12-17T00:00:00+0100"
    rewrite_record(run_dir, config=record["config"], started=record["started"])
    new = db.ingest_run(run_dir, profile="smoke")
    assert old != new and db.latest_run(CASE, "smoke")["run_id"] == new


def test_runs_filters(tmp_path, db):
    db.ingest_run(make_run_dir(tmp_path), profile="smoke")
    failed = _record("cubic-const-av-g1.1-inviscid", status="failed")
    db.ingest_run(make_run_dir(tmp_path, case_id=failed["case_id"], record=failed), profile="smoke")
    assert list(db.runs(status="failed")["case_id"]) == ["cubic-const-av-g1.1-inviscid"]
    assert len(db.runs(status=["failed", "completed"], profile="smoke")) == 2
    assert db.runs(profile="paper").empty
    assert db.runs(with_config=True)["config"][0]["eos"]["gamma"] == 1.1
    with pytest.raises(ValueError, match="no column"):
        db.runs(kernel="erf")


def test_query_is_read_only(tmp_path, db):
    db.ingest_run(make_run_dir(tmp_path), profile="smoke")
    rows = db.query("-- wall time\nSELECT case_id, wall_s FROM runs WHERE started LIKE '2026-12-15T20:11%'")
    assert list(rows["case_id"]) == [CASE]
    for sql in ("DELETE FROM runs", "  drop table runs", "UPDATE runs SET status = 'failed'"):
        with pytest.raises(DatabaseError, match="read-only"):
            db.query(sql)
    with pytest.raises(DatabaseError, match="read-only"):  # a write hidden behind WITH
        db.query("WITH doomed AS (SELECT run_id FROM runs) DELETE FROM runs WHERE run_id IN doomed")
    assert len(db.runs()) == 1
    db.ingest_run(make_run_dir(tmp_path, case_id="cubic-const-av-g1.1-inviscid"), profile="smoke")  # still writable
    assert len(db.runs()) == 2


def test_claims_are_replaced_not_duplicated(tmp_path, db):
    run_id = db.ingest_run(make_run_dir(tmp_path), profile="smoke")
    rows = [{"claim_id": "C5", "metric": "disc radius at t_end", "value": 0.25, "threshold": 0.3,
             "verdict": "holds", "details": {"cases": [CASE]}}]
    db.record_claims(run_id, rows)
    db.record_claims(run_id, [{**rows[0], "value": 0.31, "verdict": "fails"}])
    db.record_claims(None, [{"claim_id": "C7", "value": 4.2, "verdict": "holds"}], profile="smoke")
    claims = db.claims().set_index("claim_id")
    assert len(claims) == 2
    assert (claims.loc["C5", "value"], claims.loc["C5", "verdict"]) == (0.31, "fails")
    assert claims.loc["C5", "profile"] == "smoke" and claims.loc["C5", "details"] == {"cases": [CASE]}
    assert pd.isna(claims.loc["C7", "run_id"])
    with pytest.raises(ValueError, match="verdict"):
        db.record_claims(run_id, [{"claim_id": "C1", "verdict": "maybe"}])


# -- command line ------------------------------------------------------------------------------------------
def _cli(argv):
    parser = argparse.ArgumentParser(prog="lmcb")
    add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    return args.func(args)


def test_cli_ingest_list_show_query(tmp_path, url, capsys):
    run_dir = make_run_dir(tmp_path)
    figure = run_dir / "xy_rho.png"
    figure.write_bytes(b"figure")
    assert _cli(["db", "ingest", str(run_dir), "--profile", "smoke", "--url", url,
                 "--artefact", f"figure={figure}"]) == 0
    run_id = capsys.readouterr().out.split()[0]
    assert _cli(["db", "--url", url, "list", "--profile", "smoke"]) == 0
    out = capsys.readouterr().out
    assert CASE in out and run_id in out and "1 run(s)" in out
    assert _cli(["db", "list", "--url", url, "--status", "failed"]) == 0
    assert "no runs" in capsys.readouterr().out
    assert _cli(["db", "show", CASE, "--url", url, "--config"]) == 0
    out = capsys.readouterr().out
    assert CASE in out and "injected_rate" in out and "xy_rho.png" in out and '"gamma": 1.1' in out
    assert _cli(["db", "show", run_id[:8], "--url", url]) == 0
    assert run_id in capsys.readouterr().out
    assert _cli(["db", "query", "--url", url, "SELECT case_id, status FROM runs"]) == 0
    assert CASE in capsys.readouterr().out


def test_cli_errors_are_messages(tmp_path, url, capsys):
    assert _cli(["db", "list", "--url", f"sqlite:///{tmp_path / 'absent.sqlite'}"]) == 2
    assert "no results database" in capsys.readouterr().err
    assert not (tmp_path / "absent.sqlite").exists()
    connect(url).close()
    assert _cli(["db", "query", "--url", url, "DELETE FROM runs"]) == 2
    assert "read-only" in capsys.readouterr().err
    assert _cli(["db", "show", "no-such-case", "--url", url]) == 2
    assert "no run" in capsys.readouterr().err
    assert _cli(["db", "ingest", str(tmp_path), "--profile", "smoke", "--url", url]) == 2
    assert "record.json" in capsys.readouterr().err


# -- PostgreSQL --------------------------------------------------------------------------------------------
@pytest.fixture
def pg_url():
    """A throw-away schema in the server of LMCB_TEST_PG_URL, dropped afterwards."""
    base = os.environ.get("LMCB_TEST_PG_URL")
    if not base:
        pytest.skip("LMCB_TEST_PG_URL is not set (e.g. postgresql+psycopg://user@localhost/lmcb_test)")
    from sqlalchemy import create_engine, text
    from sqlalchemy.engine import make_url

    schema = f"lmcb_test_{uuid.uuid4().hex[:8]}"
    admin = create_engine(dbm._resolve_url(base))
    with admin.begin() as conn:
        conn.execute(text(f"CREATE SCHEMA {schema}"))
    url = make_url(dbm._resolve_url(base)).update_query_dict({"options": f"-csearch_path={schema}"})
    try:
        yield url.render_as_string(hide_password=False)
    finally:
        with admin.begin() as conn:
            conn.execute(text(f"DROP SCHEMA {schema} CASCADE"))
        admin.dispose()


def test_postgres_round_trip(tmp_path, pg_url):
    run_dir = make_run_dir(tmp_path)
    with connect(pg_url, migrate_to=1) as v1:
        first = v1.ingest_run(run_dir, profile="smoke")
    with connect(pg_url) as db:
        assert db.schema_version == 2
        assert db.ingest_run(run_dir, profile="smoke") == first
        assert len(db.runs()) == 1 and _count(db, "artefacts") == 3
        series = db.metrics(first, names="injected_rate")
        assert list(series["value"]) == [10.0, 15.0]
        record = copy.deepcopy(_record())
        record["config"]["time"]["t_end"] = 9.0
        rewrite_record(run_dir, config=record["config"])
        assert db.ingest_run(run_dir, profile="smoke") != first
        assert len(db.runs()) == 2
        db.record_claims(first, [{"claim_id": "C5", "value": 0.25, "verdict": "holds"}])
        db.record_claims(first, [{"claim_id": "C5", "value": 0.2, "verdict": "holds"}])
        assert list(db.claims()["value"]) == [0.2]
        with pytest.raises(DatabaseError, match="read-only"):
            db.query("WITH x AS (SELECT 1) DELETE FROM runs")
        assert list(db.query("SELECT count(*) AS n FROM runs WHERE case_id LIKE 'erf%'")["n"]) == [2]
    from sqlalchemy import create_engine, text

    other = create_engine(dbm._resolve_url(pg_url))  # another writer holding a table lock
    try:
        with other.connect() as holder, holder.begin(), connect(pg_url, timeout_s=0.3) as db:
            holder.execute(text("LOCK TABLE runs IN EXCLUSIVE MODE"))
            with pytest.raises(DatabaseLocked, match="lmcb_test|locked"):
                db.ingest_run(run_dir, profile="smoke")
            assert len(db.runs()) == 2
    finally:
        other.dispose()
