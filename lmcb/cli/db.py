"""``lmcb db``: the results database from the command line (``analysis/db/``).

    lmcb db list [--profile P] [--case C] [--status S]     one line per run
    lmcb db show RUN_ID|CASE_ID [--profile P] [--config]   a run, its metrics and artefacts
    lmcb db query "SELECT ..."                             any read-only SQL, as a table
    lmcb db ingest RUN_DIR --profile P [--artefact KIND=PATH ...]

Every subcommand takes ``--url`` (default: ``$LMCB_DB_URL``, else ``sqlite:///results/lmcb.sqlite``).
Exit status 0 on success, 2 with a message on stderr when the database refuses or fails.
"""
from __future__ import annotations

import argparse
import json
import sys

LIST_COLUMNS = ["run_id", "case_id", "profile", "status", "steps", "particle_steps", "wall_s", "code_version",
                "started"]
SHOW_FIELDS = ["run_id", "case_id", "profile", "status", "error", "code_version", "git_commit", "git_dirty", "host",
               "started", "finished", "t_end", "t_reached", "steps", "particle_steps", "n_final", "wall_s", "cpu_s",
               "compile_s", "nonfinite_events", "min_density", "min_internal_energy", "energy_error",
               "momentum_error", "run_dir", "first_ingested", "ingested"]


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add the ``db`` command (and its subcommands) to an ``add_subparsers()`` object; returns its parser.

    Each subcommand sets ``func``: ``args.func(args)`` runs it and returns the exit status.
    """
    # --url is accepted before or after the subcommand; SUPPRESS keeps a later default from
    # overwriting a value given before it.
    url = argparse.ArgumentParser(add_help=False)
    url.add_argument("--url", default=argparse.SUPPRESS,
                     help="database URL (default: $LMCB_DB_URL or sqlite:///results/lmcb.sqlite)")
    db = subparsers.add_parser("db", help="the results database: list, show, query, ingest",
                               description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    db.add_argument("--url", default=None, help=argparse.SUPPRESS)
    sub = db.add_subparsers(dest="db_command", required=True)

    p = sub.add_parser("list", parents=[url], help="one line per run")
    p.add_argument("--profile", help="only this profile")
    p.add_argument("--case", help="only this case id")
    p.add_argument("--status", choices=["completed", "failed", "interrupted", "running"], help="only this status")
    p.set_defaults(func=_command(_list, create=False))

    p = sub.add_parser("show", parents=[url], help="a run, its metrics and its artefacts")
    p.add_argument("key", metavar="RUN_ID|CASE_ID", help="run id (or a unique prefix) or case id (its latest run)")
    p.add_argument("--profile", help="profile of the case (when it ran in several)")
    p.add_argument("--config", action="store_true", help="also print the resolved config")
    p.set_defaults(func=_command(_show, create=False))

    p = sub.add_parser("query", parents=[url], help="run a read-only SQL statement (SELECT or WITH)")
    p.add_argument("sql", help='e.g. "SELECT case_id, wall_s FROM runs ORDER BY wall_s DESC"')
    p.set_defaults(func=_command(_query, create=False))

    p = sub.add_parser("ingest", parents=[url], help="ingest a run directory written by `lmcb run`")
    p.add_argument("run_dir", help="the run directory (record.json, rates.csv, profiles.nc)")
    p.add_argument("--profile", required=True, help="profile the run belongs to (smoke, quick, paper)")
    p.add_argument("--artefact", action="append", default=[], metavar="KIND=PATH",
                   help="another file of the run to record with its sha256 (repeatable)")
    p.add_argument("--marker", default=None,
                   help="write {run_id, database} here once the ingest committed (the pipeline's output file)")
    p.set_defaults(func=_command(_ingest, create=True))
    return db


def _command(handler, create: bool):
    """Wrap a handler: open the database, run it, turn database errors into a message and status 2."""

    def run(args) -> int:
        from lmcb.analysis.db import DatabaseError, connect

        try:
            with connect(args.url, create=create) as db:
                return handler(db, args)
        except (DatabaseError, ValueError) as exc:
            print(f"lmcb db {args.db_command}: {exc}", file=sys.stderr)
            return 2

    return run


def _list(db, args) -> int:
    filters = {k: v for k, v in (("profile", args.profile), ("case_id", args.case), ("status", args.status)) if v}
    frame = db.runs(**filters)
    if frame.empty:
        print(f"no runs{_described(filters)} in {db.where}")
        return 0
    print(_table(frame[LIST_COLUMNS]))
    print(f"{len(frame)} run(s) in {db.where}")
    return 0


def _show(db, args) -> int:
    run = db.run(args.key, profile=args.profile)
    width = max(map(len, SHOW_FIELDS))
    print("\n".join(f"{name:<{width}}  {_value(run.get(name))}" for name in SHOW_FIELDS))
    metrics = db.metrics([run["run_id"]])
    if not metrics.empty:
        summary = (metrics.sort_values("time").groupby("name")
                   .agg(points=("value", "size"), t_first=("time", "first"), t_last=("time", "last"),
                        last=("value", "last"), mean=("value", "mean")).reset_index())
        print("\nmetrics:\n" + _table(summary))
    artefacts = db.artefacts(run["run_id"])
    if not artefacts.empty:
        print("\nartefacts:\n" + _table(artefacts))
    if args.config:
        print("\nconfig:\n" + json.dumps(run["config"], indent=2, sort_keys=True))
    return 0


def _query(db, args) -> int:
    frame = db.query(args.sql)
    print(_table(frame) if not frame.empty else f"(no rows; columns: {', '.join(map(str, frame.columns))})")
    return 0


def _ingest(db, args) -> int:
    artefacts = []
    for item in args.artefact:
        kind, sep, path = item.partition("=")
        if not sep or not kind or not path:
            raise ValueError(f"--artefact {item!r}: expected KIND=PATH, e.g. figure=results/smoke/x/xy_rho.png")
        artefacts.append((path, kind))
    run_id = db.ingest_run(args.run_dir, profile=args.profile, artefacts=artefacts)
    print(f"{run_id}  {args.run_dir}  (profile {args.profile}) -> {db.where}")
    if args.marker:
        import json
        from pathlib import Path

        marker = Path(args.marker)
        tmp = marker.with_name(marker.name + ".tmp")
        tmp.write_text(json.dumps({"run_id": run_id, "database": str(db.where), "profile": args.profile}) + "\n")
        tmp.replace(marker)
    return 0


def _table(frame) -> str:
    """A DataFrame as plain text, all rows and columns, without the index."""
    import pandas as pd

    with pd.option_context("display.max_rows", None, "display.max_columns", None, "display.width", 250,
                           "display.max_colwidth", 80):
        return frame.to_string(index=False)


def _value(value) -> str:
    return "-" if value is None else f"{value:.6g}" if isinstance(value, float) else str(value)


def _described(filters: dict) -> str:
    return "".join(f" with {k} = {v}" for k, v in filters.items())
