"""Seconds per unit of simulated time of each paper case on a mature disc, and the grid's projection.

Every case of the paper grid is started from one mature binary state (a snapshot of a paper-profile
run, by default the W3 constant-h gamma = 1.1 case at t ~ 50: ``--state``), put under the case's own
physics (kernel, h, dissipation, gamma, viscosity, refinement, block steps: its scene at the paper
profile), advanced ``--warm`` steps untimed (compilation, the first lists) and then ``--steps`` steps
(cycles, with block steps) timed. Printed per case: seconds per unit of simulated time, particle-steps
per second, the mean step, and the projected wall time of the whole case (that rate times the case's
t_end: a disc younger than the state costs less, one older more); then the grid's total, run one case
after another and two at a time on one thread each. With ``--reference`` the C reference step of
``../shared/bench/`` is timed before and after, the day's yardstick (``bench_block_steps.py``).

    python benchmarks/bench_paper_cases.py --state RUN/snapshots/snap_00050.h5 [--cases ID ...]
        [--steps 6] [--warm 2] [--reference] [--publish README.md:paper-cases]

The state is a run's snapshot, kept outside git (a paper-profile disc is ~1e5 particles); without
``--state`` the benchmark makes one once, running the W3 case at the paper profile to ``--mature``
into ``~/.cache/lmcb/bench_state`` (hours). What carries over: positions, velocities, masses,
densities and thermal energies; h is the case's own (its injection h for constant h, C.5 from the
density for ASPH). A divergent kernel (Werf) cannot start from a compact kernel's disc: W3 lets
pairs come to 1e-3 h, and Werf's centre blows them apart in the first steps (the step collapses
even with the pairs closer than 0.2 h merged first); give those cases a state of their own kernel
with ``--state-for erf=PATH``, else their rows say why they failed.
"""
from __future__ import annotations

import argparse
import logging
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
STATE_CACHE = Path.home() / ".cache" / "lmcb" / "bench_state"
STATE_CASE = "cubic-const-av-g1.1-inviscid"


def make_state(mature: float) -> Path:
    """A snapshot of the W3 paper case at t = ``mature`` (made once, then reused)."""
    from lmcb.engine import scene as scene_mod
    from lmcb.engine.run import Run
    from lmcb.engine.snapshots import list_snapshots
    from lmcb.study.grid import Grid

    out = STATE_CACHE / f"{STATE_CASE}-t{mature:g}"
    scene = scene_mod.load_yaml(Grid.load(ROOT / "experiments" / "grid.yaml").scene_yaml(STATE_CASE, "paper"))
    scene["time"]["t_end"] = mature
    Run(scene_mod.validate(scene), out, resume="if-same").execute()
    return list_snapshots(out)[-1]


def state_particles(path, physics, scene):
    """The snapshot's particles under ``physics`` (the case's fields and h)."""
    import numpy as np

    from lmcb.engine.particles import Particles
    from lmcb.engine.snapshots import read_snapshot

    snap = read_snapshot(path)
    f = snap["fields"]
    n = f["Coordinates"].shape[0]
    p = Particles(n, effects=physics.effects())
    h = float(scene["injection"]["h"]) if physics.adaptive == "constant" else f["SmoothingLength"]
    p.add(f["Coordinates"], f["Velocities"], f["Masses"], h, f["Density"], f["InternalEnergy"])
    p.vpred[:n], p.epred[:n] = p.vel[:n], p.eint[:n]
    if physics.continuity:
        p.rhopred[:n] = p.rho[:n]
    return p, float(snap["header"]["Time"]), np.asarray(f["Masses"]).mean()


def time_case(case: str, state: Path, warm: int, steps: int, state_for=None) -> dict:
    """Advance ``case`` from ``state`` (or its kernel's in ``state_for``): ``warm`` steps untimed,
    then ``steps`` timed."""
    from lmcb.engine import scene as scene_mod
    from lmcb.engine.assemble import effects_from_scene, physics_from_scene
    from lmcb.engine.domain import Accounting
    from lmcb.engine.simulation import Simulation
    from lmcb.study.grid import Grid

    grid = Grid.load(ROOT / "experiments" / "grid.yaml")
    scene = scene_mod.validate(scene_mod.load_yaml(grid.scene_yaml(case, "paper")))
    physics = physics_from_scene(scene)
    state = (state_for or {}).get(physics.kernel, state)
    p, t0, _ = state_particles(state, physics, scene)
    out = scene["output"]
    sim = Simulation(physics, p, t0=t0, dt_max=min(out["dt_snapshot"], out["dt_rates"]),
                     effects=effects_from_scene(scene, physics, Accounting()))
    for _ in range(warm):
        sim.step()
    t_start, work0, n0 = sim.t, sim.particle_steps, sim.p.n
    start = time.perf_counter()
    for _ in range(steps):
        sim.step()
    wall = time.perf_counter() - start
    span = sim.t - t_start
    per_unit = wall / span
    return {"case": case, "n": n0, "block_levels": physics.block_levels, "t_end": scene["time"]["t_end"],
            "wall_s": wall, "span": span, "dt_mean": span / steps, "s_per_unit": per_unit,
            "particle_steps_per_s": (sim.particle_steps - work0) / wall,
            "projected_h": per_unit * scene["time"]["t_end"] / 3600.0, "rejected": sim.rejected_steps,
            "state": Path(state).name}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--state", default=None, help="a binary run's snapshot (default: make one, see --mature)")
    ap.add_argument("--state-for", nargs="+", default=[], metavar="KERNEL=PATH",
                    help="a state of its own for the cases of a kernel (Werf: erf=PATH)")
    ap.add_argument("--mature", type=float, default=50.0, help="time of the state the benchmark makes itself")
    ap.add_argument("--cases", nargs="+", default=None, help="case ids (default: the paper grid's 25)")
    ap.add_argument("--steps", type=int, default=6, help="timed steps (block-step cycles) per case")
    ap.add_argument("--warm", type=int, default=2, help="untimed steps first (compilation, first lists)")
    ap.add_argument("--reference", action="store_true", help="time the C reference step before and after")
    ap.add_argument("--rows", default=None, metavar="LOG",
                    help="tabulate (and publish) the rows a previous run printed to LOG instead of running")
    ap.add_argument("--rows-version", default=None, help="with --rows: the code version the rows were measured at")
    ap.add_argument("--publish", default=None, metavar="FILE:BLOCK",
                    help="write the table to benchmarks/results/BLOCK.md and FILE's generated block BLOCK")
    ap.add_argument("--publish-summary", default=None, metavar="FILE:BLOCK",
                    help="the same for the grid's projection alone (one line, e.g. for the README)")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    from lmcb.study.grid import Grid

    if args.rows:
        return report(printed_rows(Path(args.rows)), Path(args.state or "?"), [], args, argv)
    state = Path(args.state) if args.state else make_state(args.mature)
    cases = args.cases or Grid.load(ROOT / "experiments" / "grid.yaml").cases("paper")
    reference = []
    with tempfile.TemporaryDirectory() as tmp:
        if args.reference:
            from bench_block_steps import _reference_rate
            reference.append(_reference_rate(Path(tmp)))
        rows = []
        for case in cases:
            try:
                row = time_case(case, state, args.warm, args.steps,
                                dict(item.split("=", 1) for item in args.state_for))
            except Exception as exc:  # noqa: BLE001  (a case that cannot run is a row, not the end of the table)
                row = {"case": case, "error": f"{exc.__class__.__name__}: {exc}"}
            rows.append(row)
            print(row, flush=True)
        if args.reference:
            reference.append(_reference_rate(Path(tmp)))
    return report(rows, state, reference, args, argv)


def printed_rows(log: Path) -> list[dict]:
    """The per-case rows a run printed (one dict per line)."""
    import ast

    return [ast.literal_eval(line) for line in log.read_text().splitlines() if line.startswith("{'case'")]


def report(rows, state, reference, args, argv) -> int:
    lines = table(rows, state, args)
    if reference and None not in reference:
        lines += ["", f"C reference (N = 1e5, 58 neighbours, 2 threads), the day's yardstick: "
                      f"{reference[0]:.3g} particle-steps/s before, {reference[1]:.3g} after."]
    print("\n" + "\n".join(lines))
    how = f"one process, cases in sequence, {args.warm} untimed then {args.steps} timed steps each"
    argv = list(sys.argv[1:] if argv is None else argv)
    if args.rows:  # the measuring command, not the tabulating one
        for flag in ("--rows", "--rows-version"):
            if flag in argv:
                k = argv.index(flag)
                del argv[k:k + 2]
        how += f"; tabulated from the rows it printed ({args.rows_version or 'code version not given'})"
    from publishing import publish

    for target, text in ((args.publish, lines), (args.publish_summary, lines[-1:])):
        if target:
            publish(target, text, "bench_paper_cases.py", argv, how)
    return 0


def table(rows, state, args) -> list[str]:
    import os

    threads = os.environ.get("NUMBA_NUM_THREADS", "all")
    ok = [r for r in rows if "error" not in r]
    lines = [f"Each case from the state `{Path(state).name}` (N = {ok[0]['n'] if ok else '?'}), "
             f"{threads} numba thread(s):", "",
             "| case | L | s per unit time | particle-steps/s | mean step | projected case (h) |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        if "error" in r:
            lines.append(f"| {r['case']} | | failed: {r['error'][:80]} | | | |")
            continue
        lines.append(f"| {r['case']} | {r['block_levels']} | {r['s_per_unit']:.3g} | {r['particle_steps_per_s']:.3g} | "
                     f"{r['dt_mean']:.2g} | {r['projected_h']:.3g} |")
    total = sum(r["projected_h"] for r in ok)
    lines += ["", f"Grid ({len(ok)} of {len(rows)} cases): {total:.3g} h one after another; "
                  f"{total / 2:.3g} h two at a time on this 2-core machine (if each case's rate holds on one thread "
                  "beside another)."]
    return lines


if __name__ == "__main__":
    raise SystemExit(main())
