"""Individual (block) time steps against the global step on a grid case: cost and accuracy side by side.

Runs cases of the grid (default: the quick W3 binary, gamma = 1.1, constant h) to their end once per
``--configs`` entry ``L:s`` (``time.block_levels`` = L, Courant and force factors scaled by s; L = 0
is the global step); with several ``--case`` values one table holds them all, each case's ratios
taken to its own first configuration. Reported per run: the loop's wall time
and particle-steps (evaluations: the work measure that machine noise does not touch), the energy
budget error of record.json, and the disc at t_end (particles, radius, angular thickness, median
neighbours: lmcb.analysis.reduce.disc_diagnostics), with ratios to the first configuration. Runs are
sequential, so wall-time ratios carry the machine's noise; particle-step ratios do not.

    python benchmarks/bench_block_steps.py [--case cubic-const-av-g1.1-inviscid ...] [--profile quick]
        [--configs 0:1 3:1 3:0.5 2:0.5 3:1:step_length=pair,c_force=0.125] [--t-end T]
        [--publish docs/physics.md:asph-step-budget]

A configuration's optional third part sets ``time`` keys after the scaling (``key=value`` pairs,
comma-separated). ``--publish FILE:BLOCK`` writes the table, with the date, code version, host
and command, to ``benchmarks/results/BLOCK.md`` and into FILE's ``<!-- generated: BLOCK -->`` block.

With ``--from RUN_DIR --span T`` each configuration instead continues a run of the case from its
latest checkpoint for T time units (the paper profile's N ~ 2e4 without hours of start-up); the
energy error is then the run's budget at the end, history included, and the disc columns are those
of the last snapshot written in the span (or the checkpoint's run, if none is).

With ``--reference`` the C reference step of ``../shared/bench/`` (``bench_step.py``: N = 1e5,
58 neighbours, 2 threads) is timed before and after the configurations, so that wall times taken
on different days can be compared: this shared machine has run the same case 3x faster on one day
than on another (README, "Speed"). Each wall time is then also given in the C reference's
particle-steps (wall time x its particle-steps/s): the same on any machine, to the extent that both
scale alike.
"""
from __future__ import annotations

import argparse
import logging
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _continue_from(run_dir, scene, span, out):
    """Copy the run's checkpoint to ``out`` for ``scene`` (t_end = its time + span); returns its
    particle-step count (the checkpoint names the scene it belongs to: rewritten to this one)."""
    import shutil

    import h5py
    import numpy as np

    from lmcb.engine import checkpoint
    from lmcb.engine import scene as scene_mod

    out.mkdir(parents=True)
    shutil.copy(Path(run_dir) / "checkpoint.h5", out / "checkpoint.h5")
    with h5py.File(out / "checkpoint.h5", "r+") as f:
        scene["time"]["t_end"] = float(f["clock"].attrs["t"]) + span
        f.attrs["scene_yaml"] = scene_mod.dump(scene_mod.validate(scene))
        n = int(f.attrs["n"])
        for name in ("tick_start", "tick_end", "level"):  # block steps' arrays: each cycle sets them afresh
            if scene["time"].get("block_levels") and name not in f["particles"]:
                f["particles"].create_dataset(name, data=np.zeros(n, dtype=np.int64))
        done = int(f["clock"].attrs["particle_steps"])
    checkpoint.restamp(out / "checkpoint.h5")
    return done


def _time_keys(text):
    """``step_length=pair,c_force=0.125`` -> {"step_length": "pair", "c_force": 0.125}."""
    import yaml

    return {k: yaml.safe_load(v) for k, v in (item.split("=", 1) for item in text.split(",") if item)}


def run_config(case, profile, levels, scale, t_end, out, run_dir=None, span=None, time_keys=None):
    from lmcb.analysis.reduce import binary_of_config, disc_diagnostics
    from lmcb.engine import scene as scene_mod
    from lmcb.study.grid import Grid
    from lmcb.engine.run import Run
    from lmcb.engine.snapshots import list_snapshots, read_snapshot

    if run_dir is not None:
        scene = scene_mod.load_yaml((Path(run_dir) / "scene.yaml").read_text())
    else:
        scene = scene_mod.load_yaml(Grid.load(ROOT / "experiments" / "grid.yaml").scene_yaml(case, profile))
    if t_end is not None:
        scene["time"]["t_end"] = t_end
    scene["time"]["block_levels"] = levels  # 0 too: a run continued with --from may have used block steps
    scene["time"]["c_cfl"] = scene["time"].get("c_cfl", 0.3) * scale
    scene["time"]["c_force"] = scene["time"].get("c_force", 0.25) * scale
    scene["time"].update(time_keys or {})
    scene = scene_mod.validate(scene)
    done = _continue_from(run_dir, scene, span, out) if run_dir is not None else 0
    start = time.perf_counter()
    record = Run(scene, out, resume=run_dir is not None, force=run_dir is None).execute()
    wall = time.perf_counter() - start
    snaps = list_snapshots(out) or list_snapshots(run_dir)
    snap = read_snapshot(snaps[-1])
    f = snap["fields"]
    disc = disc_diagnostics(f["Coordinates"], f["Velocities"], f["Density"], f["InternalEnergy"],
                            f["NeighbourCount"], f["Masses"], binary_of_config(record["config"]))
    # this leg's compile only: a run continued with --from carries the compile time of its earlier legs
    compile_s = record.get("leg_compile_s", 0.0) if run_dir is not None else record.get("compile_s", 0.0)
    return {"status": record["status"], "wall_s": wall - compile_s,
            "particle_steps": record["particle_steps"] - done, "steps": record["steps"],
            "energy_error": record["health"]["energy_error"], **disc}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", nargs="+", default=["cubic-const-av-g1.1-inviscid"])
    ap.add_argument("--profile", default="quick")
    ap.add_argument("--configs", nargs="+", default=["0:1", "3:1", "3:0.5", "2:0.5"],
                    help="L:s, block levels and time-step factor scale (0:1 is the global step as configured)")
    ap.add_argument("--t-end", type=float, default=None, help="stop here instead of the case's t_end")
    ap.add_argument("--from", dest="run_dir", default=None, help="continue this run directory's checkpoint")
    ap.add_argument("--span", type=float, default=0.1, help="with --from: time units to advance")
    ap.add_argument("--publish", default=None, metavar="FILE:BLOCK",
                    help="write the table to benchmarks/results/BLOCK.md and FILE's generated block BLOCK")
    ap.add_argument("--reference", action="store_true",
                    help="time the C reference step before and after (machine speed of the day)")
    args = ap.parse_args(argv)
    # The runs' progress lines (``lmcb.run``), as `lmcb run` prints them: a paper-profile
    # configuration runs for many minutes.
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s",
                        datefmt="%H:%M:%S")
    rows = []
    reference = []
    with tempfile.TemporaryDirectory() as tmp:
        if args.reference:
            reference.append(_reference_rate(Path(tmp)))
        for case in args.case:
            for k, spec in enumerate(args.configs):
                levels, scale, *keys = spec.split(":", 2)
                row = run_config(case, args.profile, int(levels), float(scale), args.t_end,
                                 Path(tmp) / f"{case}.{k}", args.run_dir, args.span,
                                 _time_keys(keys[0]) if keys else None)
                rows.append((case, spec, row))
                print(f"{case} {spec}: {row}", flush=True)
        if args.reference:
            reference.append(_reference_rate(Path(tmp)))
    several = len(args.case) > 1
    where = (f"{args.run_dir} + {args.span}" if args.run_dir
             else f"{', '.join(args.case) if not several else 'the cases below'} at {args.profile}")
    lines = [f"{where}" + (f", t_end = {args.t_end}" if args.t_end else ""), "",
             ("| case " if several else "") + "| L:s[:time keys] | wall s (loop) | particle-steps | vs first | "
             "energy error | disc N | radius | thickness | median neighbours |",
             ("|---" if several else "") + "|---|---|---|---|---|---|---|---|---|"]
    for case, spec, r in rows:
        base = next(row for c, _, row in rows if c == case)
        lines.append((f"| {case} " if several else "") +
                     f"| {spec} | {r['wall_s']:.1f} ({r['wall_s'] / base['wall_s']:.2f}) | {r['particle_steps']:.3g} | "
                     f"{r['particle_steps'] / base['particle_steps']:.2f} | {r['energy_error']:.2g} | "
                     f"{r['disc_n']:.0f} | {r['disc_radius']:.3f} | {r['disc_thickness']:.3f} | {r['nn_median']:.0f} |")
    print("\n" + "\n".join(lines))
    if args.publish:
        _publish(args.publish, lines, argv)
    if reference and None not in reference:
        rate = sum(reference) / len(reference)
        print(f"\nC reference (N = 1e5, 2 threads): {reference[0]:.3g} particle-steps/s before, {reference[1]:.3g} after")
        for case, spec, r in rows:
            print(f"{case} {spec}: {r['wall_s']:.1f} s = the time of {r['wall_s'] * rate:.3g} C-reference particle-steps")
    elif args.reference:
        print("\nC reference not available (needs gcc and ../shared/bench/sph_ref.c)")
    return 0


def _publish(target, lines, argv):
    """The table with its provenance (``publishing.publish``)."""
    import sys

    from publishing import publish

    publish(target, lines, "bench_block_steps.py", sys.argv[1:] if argv is None else argv,
            "one run each, in sequence (wall times carry the machine's noise, particle-steps do not)")


def _reference_rate(build_dir):
    """The C reference's particle-steps/s on 2 threads (``bench_step.run_c_reference``), or None."""
    from bench_step import run_c_reference

    result = run_c_reference(100_000, 10, 2, build_dir)
    return None if result is None else result["particle_steps_per_s"]


if __name__ == "__main__":
    raise SystemExit(main())
