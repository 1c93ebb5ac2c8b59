"""The ``lmcb`` command line (SPEC §10).

    lmcb run SCENE.yaml --out DIR [--set key.path=value ...] [--resume]
    lmcb verify --out DIR          run the verification scenes and write their figures
    lmcb kernels --out DIR         Table A.1 and the kernel profiles of Figs. A.40/A.41
"""
from __future__ import annotations

import argparse
import logging
import sys


def _cmd_run(args) -> int:
    from engine.checkpoint import CheckpointError
    from engine.run import run_scene
    from engine.scene import SceneError

    try:
        record = run_scene(args.scene, args.out, overrides=args.set or (), resume=args.resume)
    except (SceneError, CheckpointError) as exc:
        print(f"lmcb run: {exc}", file=sys.stderr)
        return 2
    print(f"{record['case_id']}: {record['status']} in {record['wall_s']:.1f} s, {record['steps']} steps"
          + (f" — {record['error']}" if record["error"] else ""))
    return 0 if record["status"] == "completed" else 1


def _cmd_verify(args) -> int:
    from analysis.verification import run_verification

    run_verification(args.out, quick=args.quick)
    return 0


def _cmd_kernels(args) -> int:
    from analysis.kernel_products import write_kernel_figures, write_table_a1

    write_table_a1(args.out)
    write_kernel_figures(args.out)
    print(f"Table A.1 and Figs. A.40/A.41 written to {args.out}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="lmcb", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run one scene")
    run.add_argument("scene", help="scene YAML file")
    run.add_argument("--out", required=True, help="output directory")
    run.add_argument("--set", action="append", metavar="KEY.PATH=VALUE", help="override a scene key (repeatable)")
    run.add_argument("--resume", action="store_true", help="continue from DIR/checkpoint.h5")
    run.set_defaults(func=_cmd_run)

    verify = sub.add_parser("verify", help="run the verification scenes (Sod, Sedov)")
    verify.add_argument("--out", default="results/verification", help="output directory")
    verify.add_argument("--quick", action="store_true", help="lowest resolutions only")
    verify.set_defaults(func=_cmd_verify)

    kernels = sub.add_parser("kernels", help="Table A.1 and Figs. A.40/A.41")
    kernels.add_argument("--out", default="results/kernels", help="output directory")
    kernels.set_defaults(func=_cmd_kernels)
    return parser


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s", datefmt="%H:%M:%S")
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
