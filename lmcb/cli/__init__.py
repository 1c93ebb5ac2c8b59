"""The ``lmcb`` command line (SPEC §10).

    lmcb run SCENE.yaml --out DIR [--set key.path=value ...] [--resume | --force] [--allow-large]
    lmcb verify --out DIR          run the verification scenes and write their figures
    lmcb kernels --out DIR         Table A.1 and the kernel profiles of Figs. A.40/A.41
    lmcb cases [--profile P] [--selection paper|full]     the grid's case ids, one a line
    lmcb case CASE_ID [--profile P]                       the resolved scene YAML of one case
    lmcb rerun CASE_ID [--profile P]                      rerun one case and what depends on it

A user error is one line on stderr and exit status 2 (--debug, anywhere, shows its traceback);
`lmcb run` exits 0 when the run completed, 1 when it failed a health check, 3 when interrupted
and 4 when it could not write its outputs (docs/design.md, "The run directory").
"""
from __future__ import annotations

import argparse
import logging
import sys

from lmcb import experiments

EXIT_FAILED = 1       # the run stopped at a health limit (record.json: status failed)
EXIT_CONFIG = 2       # a user error, refused with one line on stderr: bad scene, case id, profile,
                      # checkpoint, output directory (in use, not empty, dangerous), beyond a resource bound
EXIT_INTERRUPTED = 3  # SIGINT/SIGTERM: a checkpoint was written, --resume continues
EXIT_IO = 4           # the run could not write its outputs (a full disk, an I/O error): record.json
                      # says failed with the errno and the file (--failure-ok does not cover it)
EXIT_INTERNAL = 70    # a bug (sysexits' EX_SOFTWARE): one line, the traceback with --debug

#: The longest message printed for an error (a schema error can quote a whole value).
MAX_MESSAGE = 2000


def one_line(text) -> str:
    """A message on one line: newlines and runs of spaces collapsed, cut at ``MAX_MESSAGE``."""
    text = " ".join(str(text).split())
    return text if len(text) <= MAX_MESSAGE else text[: MAX_MESSAGE - 3] + "..."


def _error(command: str, text) -> None:
    print(f"lmcb {command}: {one_line(text)}", file=sys.stderr)


def _cmd_run(args) -> int:
    from lmcb.engine.checkpoint import CheckpointError
    from lmcb.engine.rundir import RunDirError
    from lmcb.engine.run import run_scene
    from lmcb.engine.scene import SceneError

    try:
        resume = "if-same" if args.resume_if_same else args.resume
        record = run_scene(args.scene, args.out, overrides=args.set or (), resume=resume, force=args.force,
                           allow_large=args.allow_large, announce=lambda text: _error("run", text))
    except (SceneError, CheckpointError, RunDirError) as exc:
        if args.debug:
            raise
        _error("run", exc)
        return EXIT_CONFIG
    print(f"{record['case_id']}: {record['status']} in {record['wall_s']:.1f} s, {record['steps']} steps"
          + (f" — {record['error']}" if record["error"] else ""))
    if record.get("record_error"):  # record.json itself could not be written: the one place that says so
        _error("run", f"{record['record_error']}; the run {record['status']}"
               + (f": {record['error']}" if record["error"] else ""))
    if record.get("io_error") or record.get("record_error"):
        return EXIT_IO
    if record["status"] == "completed":
        return 0
    if record["status"] == "interrupted":
        return EXIT_INTERRUPTED
    # A physics failure (a health limit crossed) is a result of the experiment: the pipeline
    # records it (--failure-ok) instead of stopping every other case.
    return 0 if args.failure_ok else EXIT_FAILED


def _grid(args):
    from lmcb.study.grid import Grid

    return Grid.load(args.grid or experiments.path("grid.yaml"))


def _cmd_cases(args) -> int:
    grid = _grid(args)
    grid.profile(args.profile)
    print("\n".join(grid.cases(args.selection)))
    return 0


def _cmd_case(args) -> int:
    sys.stdout.write(_grid(args).scene_yaml(args.case_id, args.profile))
    return 0


def _cmd_rerun(args) -> int:
    """Rerun one case and rebuild what depends on it (its dataset, database row, figures, tables,
    reports); with --only, the case's run alone."""
    import subprocess

    grid = _grid(args)
    grid.parse(args.case_id)
    grid.profile(args.profile)
    record = f"results/{args.profile}/{args.case_id}/record.json"
    targets = [record] if args.only else ["reproduce_all"]
    cmd = ["snakemake", "--cores", str(args.cores), "--config", f"profile={args.profile}",
           "--forcerun", record, "--", *targets]
    print("+", " ".join(cmd), flush=True)
    return subprocess.call(cmd)


def _cmd_verify(args) -> int:
    from lmcb.study.verification import run_verification

    run_verification(args.out, args.scenes or experiments.path("scenes"), quick=args.quick)
    return 0


def _cmd_kernels(args) -> int:
    from lmcb.analysis.kernel_products import write_kernel_figures, write_table_a1

    write_table_a1(args.out)
    write_kernel_figures(args.out)
    print(f"Table A.1 and Figs. A.40/A.41 written to {args.out}")
    return 0


class Parser(argparse.ArgumentParser):
    """argparse with its usage errors on one line (``lmcb run: error: ...``), exit status 2."""

    def error(self, message):
        self.exit(EXIT_CONFIG, f"{self.prog}: error: {one_line(message)} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="lmcb", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of an error (anywhere on the command line)")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run one scene")
    run.add_argument("scene", help="scene YAML file")
    run.add_argument("--out", required=True, help="output directory")
    run.add_argument("--set", action="append", metavar="KEY.PATH=VALUE", help="override a scene key (repeatable)")
    how = run.add_mutually_exclusive_group()
    how.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint.h5")
    how.add_argument("--resume-if-same", action="store_true",
                     help="resume when DIR holds a usable checkpoint of this same scene, else start fresh "
                          "(replacing the run's own files in DIR; the pipeline's mode)")
    how.add_argument("--force", action="store_true",
                     help="start afresh even where DIR holds a run (its files are replaced, and named) or "
                          "other files (kept)")
    run.add_argument("--allow-large", "--no-limits", dest="allow_large", action="store_true",
                     help="run a scene beyond the resource bounds (snapshots, rate rows, particle memory, "
                          "disk: lmcb.engine.limits)")
    run.add_argument("--failure-ok", action="store_true",
                     help="exit 0 when the run failed a health check (the record says so); the pipeline uses it")
    run.set_defaults(func=_cmd_run)

    for name, helptext in (("cases", "list the grid's case ids"), ("case", "print one case's resolved scene"),
                           ("rerun", "rerun one case through the pipeline (snakemake --forcerun)")):
        cmd = sub.add_parser(name, help=helptext)
        if name != "cases":
            cmd.add_argument("case_id", help="case id (SPEC §10)")
        cmd.add_argument("--profile", default="quick", help="resolution profile (default: quick)")
        cmd.add_argument("--grid", default=None, help="grid file (default: experiments/grid.yaml)")
        if name == "cases":
            cmd.add_argument("--selection", default="paper",
                             help="paper (SPEC §7), full (the factorial) or a selection of the grid file")
        if name == "rerun":
            cmd.add_argument("--cores", type=int, default=2)
            cmd.add_argument("--only", action="store_true", help="rerun the case alone, not what depends on it")
        cmd.set_defaults(func={"cases": _cmd_cases, "case": _cmd_case, "rerun": _cmd_rerun}[name])

    from lmcb.cli.analysis import add_commands
    from lmcb.cli.db import add_parser as add_db_parser

    from lmcb.analysis.publish import add_parser as add_publish_parser
    from lmcb.cli.study import add_parser as add_accuracy_cost_parser
    from lmcb.cli.study import add_calibration_parser, add_job_parsers, add_record_parser, add_stability_parser
    from lmcb.engine.export import add_parser as add_export_parser

    add_commands(sub)
    add_accuracy_cost_parser(sub)
    add_stability_parser(sub)
    add_calibration_parser(sub)
    add_record_parser(sub)
    add_job_parsers(sub)
    add_publish_parser(sub)
    add_db_parser(sub)
    add_export_parser(sub)

    verify = sub.add_parser("verify", help="run the verification scenes (Sod, Sedov)")
    verify.add_argument("--out", default="results/verification", help="output directory")
    verify.add_argument("--quick", action="store_true", help="lowest resolutions only")
    verify.add_argument("--scenes", default=None, help="folder of sod.yaml and sedov.yaml (default: experiments/scenes)")
    verify.set_defaults(func=_cmd_verify)

    kernels = sub.add_parser("kernels", help="Table A.1 and Figs. A.40/A.41")
    kernels.add_argument("--out", default="results/kernels", help="output directory")
    kernels.set_defaults(func=_cmd_kernels)
    return parser


def _refusals() -> tuple:
    """Refusals of the grid and the analysis commands: shown as a message, not a traceback.
    (Imported when an exception is raised: a command that needs none of them starts faster.)"""
    from lmcb.study.grid import GridError

    from lmcb.analysis.claims import ClaimsError
    from lmcb.analysis.compare import CompareError
    from lmcb.analysis.figures import FigureError
    from lmcb.analysis.reduce import ReductionError

    from lmcb.analysis.accuracy_cost import StudyError
    from lmcb.analysis.db import DatabaseError
    from lmcb.analysis.publish import PublishError
    from lmcb.study.calibration import CalibrationError
    from lmcb.study.record import RecordError
    from lmcb.study.jobs import ResourcesError
    from lmcb.study.stability import SuiteError

    return (GridError, ClaimsError, CompareError, FigureError, ReductionError, StudyError, DatabaseError, SuiteError,
            PublishError, CalibrationError, RecordError, ResourcesError)


def _user_errors() -> tuple:
    """Errors of what the user gave (one line, exit 2): the refusals, and the engine's own."""
    from lmcb.engine.checkpoint import CheckpointError
    from lmcb.engine.rundir import RunDirError
    from lmcb.engine.scene import SceneError
    from lmcb.engine.snapshots import SnapshotError

    return (*_refusals(), SceneError, CheckpointError, RunDirError, SnapshotError)


def _describe_os_error(exc: OSError) -> str:
    import errno

    code = errno.errorcode.get(exc.errno, "") if exc.errno else ""
    where = f"{exc.filename}: " if exc.filename else ""
    return f"{where}{exc.strerror or exc}" + (f" ({code})" if code else "")


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv  # anywhere on the line, not only before the command
    if debug:
        argv = ["--debug"] + [a for a in argv if a != "--debug"]
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s",
                        datefmt="%H:%M:%S")
    if args.verbose:  # lmcb's own debug lines only: numba's compiler at DEBUG writes megabytes a second
        logging.getLogger("lmcb").setLevel(logging.DEBUG)
    command = getattr(args, "command", "")
    try:
        return args.func(args)
    except KeyboardInterrupt:
        if debug:
            raise
        _error(command, "interrupted")
        return 130
    except Exception as exc:  # noqa: BLE001  (every error is one line; the traceback with --debug)
        if debug:
            raise
        try:
            user = _user_errors()
        except Exception:  # noqa: BLE001  (a module that cannot be imported is a bug, said below)
            user = ()
        if isinstance(exc, user):
            _error(command, exc)
            return EXIT_CONFIG
        if isinstance(exc, OSError):  # a file that is missing, unreadable, not writable
            _error(command, _describe_os_error(exc))
            return EXIT_CONFIG
        if isinstance(exc, MemoryError):
            _error(command, "out of memory (MemoryError); the scene asks for more than this machine has")
            return EXIT_CONFIG
        _error(command, f"internal error: {exc.__class__.__name__}: {exc} (rerun with --debug for the traceback)")
        return EXIT_INTERNAL

