"""``lmcb accuracy-cost`` and ``lmcb stability``: the command line of the study's runners.

    lmcb accuracy-cost jobs|run|bench|collect [--study FILE] [--profile P] ...   (lmcb.study.accuracy_cost)
    lmcb stability run|list [--suite FILE] ...                                   (lmcb.study.stability)
"""
from __future__ import annotations

import argparse
import math

from lmcb import experiments
from lmcb.study import accuracy_cost as ac
from lmcb.study import stability


# --- lmcb accuracy-cost -------------------------------------------------------------------------------------
def _cmd_run(args) -> int:
    study = ac.load_study(args.study)
    result = ac.run_job(study, args.choice, args.problem, args.resolution, args.profile, args.out)
    print(f"{args.out}: {result['status']}" + (f" ({result['error']})" if result.get("error") else ""))
    return 0


def _fmt(x, spec: str) -> str:
    return "–" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, spec)


def _cmd_bench(args) -> int:
    study = ac.load_study(args.study)
    result = ac.cost_bench(study, args.profile, args.out)
    for cid, r in result["choices"].items():
        print(f"{cid:32s} {r['status']:7s} {_fmt(r.get('ns_per_particle_step'), '.0f'):>8s} ns/particle-step "
              f"{_fmt(r.get('neighbours_mean'), '.1f'):>7s} neighbours" + (f"  {r['error']}" if r.get("error") else ""))
    return 0


def _cmd_collect(args) -> int:
    study = ac.load_study(args.study)
    out = ac.collect(study, args.profile, args.runs, args.bench, args.db_url, args.out)
    print(out["verdict"])
    return 0


def _cmd_jobs(args) -> int:
    study = ac.load_study(args.study)
    for job in ac.jobs(study, args.profile):
        print(" ".join(job))
    return 0


def _add_subcommands(sub) -> None:
    """The subcommands ``jobs``, ``run``, ``bench`` and ``collect`` on an ``add_subparsers()`` object."""
    study = argparse.ArgumentParser(add_help=False)
    study.add_argument("--study", default=str(experiments.path("accuracy_cost.yaml")),
                       help="study file (default: experiments/accuracy_cost.yaml)")
    study.add_argument("--profile", default="quick", help="resolution profile of the study file (default: quick)")
    p = sub.add_parser("jobs", parents=[study], help="list the (choice, problem, resolution) jobs of a profile")
    p.set_defaults(func=_cmd_jobs)
    p = sub.add_parser("run", parents=[study], help="run one (choice, problem, resolution) and write its JSON")
    p.add_argument("--choice", required=True)
    p.add_argument("--problem", required=True, choices=ac.PROBLEMS)
    p.add_argument("--resolution", required=True, type=float, help="particles per unit length")
    p.add_argument("--out", required=True, help="the job's JSON (its run directory is the same path without .json)")
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("bench", parents=[study], help="the interleaved cost benchmark of every choice")
    p.add_argument("--out", required=True, help="JSON file")
    p.set_defaults(func=_cmd_bench)
    p = sub.add_parser("collect", parents=[study], help="table, Pareto plot and verdict from the jobs' JSONs")
    p.add_argument("--runs", nargs="+", required=True, help="the jobs' JSON files")
    p.add_argument("--bench", default=None, help="the benchmark's JSON")
    p.add_argument("--db-url", default=None, help="results database URL (default: $LMCB_DB_URL or results/lmcb.sqlite)")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=_cmd_collect)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``accuracy-cost`` (subcommands ``jobs``, ``run``, ``bench``, ``collect``) to the ``lmcb``
    ``add_subparsers()`` object; each subcommand sets ``func`` (``args.func(args)`` returns the exit
    status; a :class:`StudyError` is a refusal to print). Returns the command's parser."""
    cmd = subparsers.add_parser("accuracy-cost", help="the accuracy-cost study (SPEC §9): jobs, run, bench, collect",
                                description=ac.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_subcommands(cmd.add_subparsers(dest="ac_command", required=True))
    return cmd


# --- lmcb stability -----------------------------------------------------------------------------------------
def add_stability_parser(sub) -> None:
    """Add ``stability`` (subcommands ``run``, ``list``) to the ``lmcb`` ``add_subparsers()`` object."""
    p = sub.add_parser("stability", help="the stability suite of hard cases (run, list)")
    s = p.add_subparsers(dest="stability_cmd", required=True)
    r = s.add_parser("run", help="run the hard cases and write stability.{csv,md}")
    r.add_argument("--out", default="results/stability")
    r.add_argument("--only", nargs="+", metavar="CASE", help="run only these cases")
    r.add_argument("--long", action="store_true", help="also run the long variants (e.g. 50 orbits)")
    r.add_argument("--suite", default=str(experiments.path("stability.yaml")))
    r.add_argument("--failure-ok", action="store_true",
                   help="exit 0 even when a case is UNSTABLE (the table records it; the pipeline's use)")
    r.set_defaults(func=_cmd_stability_run)
    ls = s.add_parser("list", help="list the hard cases")
    ls.add_argument("--suite", default=str(experiments.path("stability.yaml")))
    ls.set_defaults(func=_cmd_stability_list)


def _cmd_stability_run(args: argparse.Namespace) -> int:
    df = stability.run_suite(args.out, args.suite, args.only, args.long)
    print(df[["case", "verdict", "energy_error", "check_detail"]].to_string(index=False))
    print(f"{args.out}/stability.md")
    return 0 if args.failure_ok or (df["verdict"] != "UNSTABLE").all() else 1


def _cmd_stability_list(args: argparse.Namespace) -> int:
    for case in stability.load_suite(args.suite).values():
        print(f"{case.name:28s} {'(long) ' if case.long else ''}{case.what}")
    return 0
