"""``lmcb accuracy-cost``, ``lmcb stability`` and ``lmcb calibration``: the study's runners.

    lmcb accuracy-cost jobs|run|bench|collect [--study FILE] [--profile P] ...   (lmcb.study.accuracy_cost)
    lmcb stability run|list [--suite FILE] ...                                   (lmcb.study.stability)
    lmcb calibration runs|scene|table [--calibration FILE] ...                   (lmcb.study.calibration)
    lmcb record add|check|list|restore [--root results-of-record] ...             (lmcb.study.record)
    lmcb record park|unpark|parked [--parked-root results-in-progress] ...       (lmcb.study.parking)
    lmcb run-job --scene-yaml TEXT --out DIR --log FILE [--threads N] [--parked NAME]  (lmcb.study.jobs)
    lmcb job-resources CASE_ID --profile P [--resources FILE]                 (lmcb.study.jobs)
"""
from __future__ import annotations

import argparse
import math
import sys

from lmcb import experiments
from lmcb.study import accuracy_cost as ac
from lmcb.study import jobs
from lmcb.study import parking, record
from lmcb.study import stability

# lmcb.study.calibration is imported by its commands: every `lmcb` process builds this parser, and
# that import (xarray, pandas, the analysis) took ~1 s of each.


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


# --- lmcb calibration ---------------------------------------------------------------------------------------
def add_calibration_parser(sub) -> None:
    """Add ``calibration`` (subcommands ``runs``, ``scene``, ``table``) to the ``lmcb`` ``add_subparsers()`` object."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--calibration", default=str(experiments.path("calibration.yaml")),
                        help="calibration file (default: experiments/calibration.yaml)")
    p = sub.add_parser("calibration", help="the L1 stream's calibration against the paper's numbers (runs, scene, table)")
    s = p.add_subparsers(dest="calibration_cmd", required=True)
    r = s.add_parser("runs", parents=[common], help="list the (reading, case) runs, one 'READING CASE' a line")
    r.set_defaults(func=_cmd_calibration_runs)
    sc = s.add_parser("scene", parents=[common], help="the resolved scene YAML of one case under one reading")
    sc.add_argument("reading")
    sc.add_argument("case_id")
    sc.add_argument("--grid", default=None, help="grid file (default: experiments/grid.yaml)")
    sc.set_defaults(func=_cmd_calibration_scene)
    t = s.add_parser("table", parents=[common], help="calibration.{csv,md} and calibration_summary.{csv,md}")
    t.add_argument("--dataset", action="append", default=[], metavar="READING/CASE=PATH",
                   help="the profiles.nc of one run (repeatable; a run not given shows as 'no run')")
    t.add_argument("--out", required=True, help="output directory")
    t.set_defaults(func=_cmd_calibration_table)


def _cmd_calibration_runs(args) -> int:
    from lmcb.study import calibration

    for reading, case in calibration.runs(calibration.load(args.calibration)):
        print(reading, case)
    return 0


def _cmd_calibration_scene(args) -> int:
    from lmcb.engine import scene as scene_mod
    from lmcb.study import calibration
    from lmcb.study.grid import Grid

    spec = calibration.load(args.calibration)
    grid = Grid.load(args.grid or experiments.path("grid.yaml"))
    sys.stdout.write(scene_mod.dump(calibration.reading_scene(grid, spec, args.reading, args.case_id)))
    return 0


def _cmd_calibration_table(args) -> int:
    from lmcb.analysis import calibration as table
    from lmcb.study import calibration

    spec = calibration.load(args.calibration)
    paths = {}
    for item in args.dataset:
        key, sep, path = item.partition("=")
        reading, slash, case = key.partition("/")
        if not (sep and slash) or (reading, case) not in calibration.runs(spec):
            raise calibration.CalibrationError(f"--dataset {item!r}: expected READING/CASE=PATH with a run of the "
                                               f"calibration file ({', '.join(f'{r}/{c}' for r, c in calibration.runs(spec))})")
        paths[(reading, case)] = path
    rows, summary = table.write(spec, paths, args.out)
    print(summary[["reading", "stream_per_t", "targets_met", "targets", "distance"]].to_string(index=False))
    print(f"{args.out}/calibration.md")
    return 0


# --- lmcb record --------------------------------------------------------------------------------------------
def add_record_parser(sub) -> None:
    """Add ``record`` (subcommands ``add``, ``check``, ``list``, ``restore``, ``park``, ``unpark``, ``parked``) to the ``lmcb`` ``add_subparsers()``."""
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--root", default="results-of-record", help="the record's folder (default: results-of-record)")
    p = sub.add_parser("record", help="the results of record shipped in the repository (add, check, list, restore), and runs in progress (park, unpark, parked)")
    s = p.add_subparsers(dest="record_cmd", required=True)
    a = s.add_parser("add", parents=[common], help="copy a completed, reduced run into the record")
    a.add_argument("run_dir")
    a.add_argument("--as", dest="name", required=True, help="its name in the record, e.g. paper/<case_id>")
    a.set_defaults(func=_cmd_record_add)
    c = s.add_parser("check", parents=[common], help="every recorded file present with the manifest's sha256")
    c.set_defaults(func=_cmd_record_check)
    ls = s.add_parser("list", parents=[common], help="the recorded runs with code version, t_end and wall time")
    ls.set_defaults(func=_cmd_record_list)
    r = s.add_parser("restore", parents=[common], help="copy a recorded run's files into a results folder")
    r.add_argument("name")
    r.add_argument("--out", required=True)
    r.set_defaults(func=_cmd_record_restore)
    parked = argparse.ArgumentParser(add_help=False)
    parked.add_argument("--parked-root", default=parking.ROOT,
                        help=f"the folder of runs in progress (default: {parking.ROOT})")
    pk = s.add_parser("park", parents=[parked], help="keep an unfinished run's checkpoint and time series so far "
                                                     "in the repository, to resume on another machine")
    pk.add_argument("run_dir")
    pk.add_argument("--as", dest="name", required=True, help="its name, e.g. paper/<case_id>")
    pk.set_defaults(func=_cmd_record_park)
    up = s.add_parser("unpark", parents=[parked], help="copy a parked run into a run directory to resume it")
    up.add_argument("name")
    up.add_argument("--out", required=True, help="the run directory (then `lmcb run --resume`)")
    up.set_defaults(func=_cmd_record_unpark)
    pl = s.add_parser("parked", parents=[parked], help="the parked runs and the time each has reached")
    pl.set_defaults(func=_cmd_record_parked)
    a.add_argument("--parked-root", default=parking.ROOT,
                   help=f"a parking of the same name there is removed (default: {parking.ROOT})")


def _cmd_record_add(args) -> int:
    entry = record.add(args.run_dir, args.name, args.root)
    size = sum(f["bytes"] for f in entry["files"].values())
    print(f"{args.root}/{args.name}: {entry['case_id']} at {entry['code_version']}, {size / 1e6:.2f} MB")
    if parking.remove(args.name, args.parked_root):
        print(f"{args.parked_root}/{args.name}: its parking removed (the run is recorded)")
    return 0


def _cmd_record_park(args) -> int:
    entry = parking.park(args.run_dir, args.name, args.parked_root)
    size = sum(f["bytes"] for f in entry["files"].values())
    print(f"{args.parked_root}/{args.name}: parked at t = {entry['t']:.6g}, {size / 1e6:.2f} MB")
    return 0


def _cmd_record_unpark(args) -> int:
    t = parking.unpark(args.name, args.out, args.parked_root)
    print(f"{args.out}: {args.name} from t = {t:.6g}; resume it with `lmcb run {args.out}/scene.yaml --out {args.out} --resume`")
    return 0


def _cmd_record_parked(args) -> int:
    for name, e in parking.read_manifest(args.parked_root)["runs"].items():
        size = sum(f["bytes"] for f in e["files"].values())
        print(f"{name:70s} t = {e['t']:<10.6g} parked {e['parked']}  {size / 1e6:.1f} MB")
    return 0


def _cmd_record_check(args) -> int:
    problems = record.check(args.root)
    for p in problems:
        print(p)
    n = len(record.read_manifest(args.root)["runs"])
    print(f"{args.root}: {n} runs, " + ("every file checks" if not problems else f"{len(problems)} problems"))
    return 1 if problems else 0


def _cmd_record_list(args) -> int:
    for name, e in record.read_manifest(args.root)["runs"].items():
        wall = e.get("wall_s") or float("nan")
        print(f"{name:70s} {e.get('code_version')}  t_end {e.get('t_end')}  {wall / 60:7.1f} min")
    return 0


def _cmd_record_restore(args) -> int:
    record.restore(args.root, args.name, args.out)
    print(f"{args.out}: restored {args.name}")
    return 0


# --- lmcb run-job, lmcb job-resources -----------------------------------------------------------------------
def add_job_parsers(sub) -> None:
    """Add ``run-job`` (one SPH run as a workflow job) and ``job-resources`` to the ``lmcb`` subparsers."""
    p = sub.add_parser("run-job", help="one run as a workflow job: DIR/case.yaml, resume, log and history.log",
                       description=jobs.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scene-yaml", required=True, help="the resolved scene (YAML text)")
    p.add_argument("--out", required=True, help="the run's directory")
    p.add_argument("--log", required=True, help="the job's log (emptied; DIR/history.log is appended to)")
    p.add_argument("--threads", type=int, default=1, help="numba threads of the run")
    p.add_argument("--parked", metavar="NAME", help="a run in progress (`lmcb record parked`) to go on from when "
                                                   "the run directory has no checkpoint, e.g. paper/<case_id>")
    p.set_defaults(func=_cmd_run_job)
    r = sub.add_parser("job-resources", help="threads, mem_mb and runtime of one case's run (workflow/resources.yaml)")
    r.add_argument("case_id")
    r.add_argument("--profile", default="quick")
    r.add_argument("--resources", default="workflow/resources.yaml")
    r.set_defaults(func=_cmd_job_resources)


def _cmd_run_job(args) -> int:
    status = jobs.run_scene_job(args.scene_yaml, args.out, args.log, args.threads, parked=args.parked)
    if status != 0:
        print(f"lmcb run-job: lmcb run exited {status} (see {args.log})", file=sys.stderr)
    return status


def _cmd_job_resources(args) -> int:
    res = jobs.job_resources(jobs.load_resources(args.resources), args.case_id, args.profile)
    fam = jobs.family(jobs.load_resources(args.resources), args.case_id)["name"]
    print(f"{args.case_id} ({fam}, {args.profile}): threads={res['threads']} mem_mb={res['mem_mb']} "
          f"runtime={res['runtime']} min")
    return 0
