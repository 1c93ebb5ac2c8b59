"""Two revisions of the engine on one grid case: CPU and wall time side by side, and bit-identity.

Checks out ``--base`` (a git revision) into a temporary worktree and runs the case there and in
this checkout (or ``--head``, another revision), each in its own process with its own numba
cache: one warm-up run per revision (compilation), then ``--repeats`` timed runs alternating
base and head, so that the machine's load drifts over both alike. Reported: the best wall and
CPU time of each (the best is the run least disturbed by other jobs; CPU time counts only this
process, so it is the steadier measure on a shared machine), the ratios head/base, the steps
and particle-steps, and whether the final snapshots are equal bit for bit (a pure speed change
must keep them equal).

    python benchmarks/bench_commits.py --base HEAD~1 [--head REV] \
        [--case wendland_c2-const-av-g1.1-inviscid] [--profile quick] [--t-end 6] [--repeats 2] \
        [--set time.block_levels=4 ...] [--from RUN_DIR --span T] [--publish docs/design.md:BLOCK]

``--from RUN_DIR --span T``: each run goes on from the checkpoint of a run of the case for T time
units (a mature disc, where a case spends its time, without its start-up).

``--publish FILE:BLOCK`` writes the table, with the date, code version, host and command, to
``benchmarks/results/BLOCK.md`` and into FILE's ``<!-- generated: BLOCK -->`` block.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def worker(root: Path, case: str, profile: str, t_end: float, overrides=(), start=None, span=None) -> dict:
    """Run the case with the engine of ``root`` (this process imports it); JSON-able summary. With
    ``start`` (a run directory of the case) the run goes on from its checkpoint for ``span``."""
    import hashlib
    import time

    import numpy as np

    engine, scene_mod, Grid, Run, list_snapshots, read_snapshot = _import_engine(root)
    if Path(engine.__file__).resolve().parent.parent != root.resolve():
        raise SystemExit(f"imported {engine.__file__}, not the engine of {root}")
    scene = scene_mod.load_yaml(Grid.load(root / "experiments" / "grid.yaml").scene_yaml(case, profile))
    scene["time"]["t_end"] = t_end
    for item in overrides:  # section.key=value, the value read as YAML
        key, value = item.split("=", 1)
        section, name = key.split(".", 1)
        scene.setdefault(section, {})[name] = scene_mod.load_yaml(value)
    scene = scene_mod.validate(scene)
    with tempfile.TemporaryDirectory() as out:
        if start is not None:
            _continue(root, start, scene, span, Path(out))
        wall0, cpu0 = time.perf_counter(), time.process_time()
        record = Run(scene, Path(out), resume=start is not None, force=start is None).execute()
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
        fields = read_snapshot(list_snapshots(Path(out))[-1])["fields"]
    digest = hashlib.sha1()
    for name in sorted(fields):
        digest.update(np.ascontiguousarray(fields[name]).tobytes())
    return {"status": record["status"], "wall_s": wall, "cpu_s": cpu, "steps": record["steps"],
            "particle_steps": record["particle_steps"], "digest": digest.hexdigest()}


def _continue(root: Path, run_dir, scene: dict, span: float, out: Path) -> None:
    """``out`` holds ``run_dir``'s checkpoint, re-stamped for ``scene`` ending ``span`` after it
    (with the checkpoint module of the revision under test)."""
    import importlib
    import shutil

    import h5py

    checkpoint = importlib.import_module("lmcb.engine.checkpoint")
    scene_mod = importlib.import_module("lmcb.engine.scene")
    shutil.copy(Path(run_dir) / "checkpoint.h5", out / "checkpoint.h5")
    with h5py.File(out / "checkpoint.h5", "r+") as f:
        scene["time"]["t_end"] = float(f["clock"].attrs["t"]) + span
        f.attrs["scene_yaml"] = scene_mod.dump(scene_mod.validate(scene))
    checkpoint.restamp(out / "checkpoint.h5")


def _import_engine(root: Path):
    """The engine of the checkout ``root``, imported in this process (no install needed): the one
    package ``lmcb`` (folders mapped as pyproject.toml maps them), or a revision from before it,
    whose top-level packages were ``engine`` and ``analysis``."""
    import importlib
    import importlib.util

    if (root / "lmcb" / "__init__.py").is_file():
        folders = {"lmcb": root / "lmcb", "lmcb.engine": root / "engine", "lmcb.analysis": root / "analysis"}

        class CheckoutFinder:  # ahead of any installed lmcb (this venv's editable one included)
            @staticmethod
            def find_spec(name, path=None, target=None):
                if name not in folders:
                    return None
                return importlib.util.spec_from_file_location(
                    name, folders[name] / "__init__.py", submodule_search_locations=[str(folders[name])])

        sys.meta_path.insert(0, CheckoutFinder)
        names = ("lmcb.engine", "lmcb.engine.scene", "lmcb.study.grid", "lmcb.engine.run", "lmcb.engine.snapshots")
    else:
        sys.path.insert(0, str(root))
        names = ("engine", "engine.scene", "engine.grid", "engine.run", "engine.snapshots")
    engine, scene_mod, grid, run, snapshots = (importlib.import_module(n) for n in names)
    return engine, scene_mod, grid.Grid, run.Run, snapshots.list_snapshots, snapshots.read_snapshot


def run_in(root: Path, cache: Path, args) -> dict:
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache))
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(root), "--case", args.case,
           "--profile", args.profile, "--t-end", str(args.t_end), *[f"--set={x}" for x in args.set]]
    if args.start:
        cmd += ["--from", str(Path(args.start).resolve()), "--span", str(args.span)]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if proc.returncode:
        raise SystemExit(f"the run in {root} failed:\n{proc.stderr[-3000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def checkout(rev: str, where: Path) -> Path:
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(where), rev], check=True,
                   capture_output=True)
    return where


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", help="git revision to compare against (required)")
    ap.add_argument("--head", default=None, help="git revision (default: this checkout as it is)")
    ap.add_argument("--case", default="wendland_c2-const-av-g1.1-inviscid")
    ap.add_argument("--profile", default="quick")
    ap.add_argument("--t-end", type=float, default=6.0)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="override a scene value (YAML), e.g. --set time.block_levels=4")
    ap.add_argument("--from", dest="start", default=None, metavar="RUN_DIR",
                    help="go on from this run's checkpoint (a run of --case) for --span instead of from t = 0")
    ap.add_argument("--span", type=float, default=1.0, help="with --from: the time units run")
    ap.add_argument("--publish", default=None, metavar="FILE:BLOCK",
                    help="also write the table to benchmarks/results/BLOCK.md and FILE's generated block BLOCK")
    ap.add_argument("--worker", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(Path(args.worker), args.case, args.profile, args.t_end, args.set, args.start,
                                args.span)))
        return 0
    if not args.base:
        ap.error("--base is required: the git revision to compare against")

    with tempfile.TemporaryDirectory(prefix="bench_commits_") as tmp:
        tmp = Path(tmp)
        roots = {"base": checkout(args.base, tmp / "base"),
                 "head": checkout(args.head, tmp / "head") if args.head else ROOT}
        try:
            runs = {k: [] for k in roots}
            for k, root in roots.items():
                print(f"{k}: warm-up run (compiles into {tmp / ('cache_' + k)})", flush=True)
                run_in(root, tmp / f"cache_{k}", args)
            for r in range(args.repeats):
                for k, root in roots.items():
                    res = run_in(root, tmp / f"cache_{k}", args)
                    runs[k].append(res)
                    print(f"{k} run {r + 1}: wall {res['wall_s']:.2f} s, cpu {res['cpu_s']:.2f} s, "
                          f"{res['steps']} steps, digest {res['digest'][:12]}", flush=True)
        finally:
            for k, root in roots.items():
                if root != ROOT:
                    subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(root)],
                                   capture_output=True)
    best = {k: {m: min(x[m] for x in v) for m in ("wall_s", "cpu_s")} for k, v in runs.items()}
    same = len({x["digest"] for v in runs.values() for x in v}) == 1
    span = f"from {args.start}, {args.span} time units" if args.start else f"t_end {args.t_end}"
    print(f"\n{args.case} ({args.profile}, {span}{', ' + ' '.join(args.set) if args.set else ''}), "
          f"best of {args.repeats}:")
    for k in roots:
        print(f"  {k:5s} wall {best[k]['wall_s']:8.2f} s   cpu {best[k]['cpu_s']:8.2f} s   "
              f"steps {runs[k][0]['steps']}   particle-steps {runs[k][0]['particle_steps']}")
    print(f"  head/base: wall {best['head']['wall_s'] / best['base']['wall_s']:.3f}, "
          f"cpu {best['head']['cpu_s'] / best['base']['cpu_s']:.3f}; final snapshots "
          f"{'bit-identical' if same else 'DIFFER'}")
    if args.publish:
        from publishing import publish

        head = args.head or "this checkout"
        lines = [f"{args.case} at {args.profile}, {span}{', ' + ' '.join(args.set) if args.set else ''}: "
                 f"base `{args.base}`, head `{head}`", "",
                 "| revision | wall s | CPU s | steps | particle-steps |", "|---|---:|---:|---:|---:|"]
        lines += [f"| {k} | {best[k]['wall_s']:.1f} | {best[k]['cpu_s']:.1f} | {runs[k][0]['steps']} | "
                  f"{runs[k][0]['particle_steps']:.3g} |" for k in roots]
        lines += ["", f"head/base: wall {best['head']['wall_s'] / best['base']['wall_s']:.3f}, CPU "
                      f"{best['head']['cpu_s'] / best['base']['cpu_s']:.3f}; final snapshots "
                      f"{'bit-identical' if same else 'differ'}."]
        publish(args.publish, lines, "bench_commits.py", argv if argv is not None else sys.argv[1:],
                f"best of {args.repeats} alternating runs each, one process at a time (CPU time is the steadier "
                "measure on a shared machine)")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
