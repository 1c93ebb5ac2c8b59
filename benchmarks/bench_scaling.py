"""Particle-steps per second of the engine's whole step from N = 1e3 to 1e6 (issue 7: flat in N).

Every N is stepped as a run steps it (Courant leapfrog steps, the neighbour list kept across
steps) for the same number of steps: ``--warmup`` steps, then ``--rounds`` timed rounds of
``--steps`` steps, so that every N is timed in the same state of its flow (after the same
number of Courant steps, i.e. the same time in units of h / c_s). Where a round's steps take less
than ``--block`` seconds (small N), they are repeated from a copy of the round's starting state
and the median is taken, so that the small-N timings are not a few milliseconds long. Three runs
per N, bit-identical to each other and advanced in interleaved rounds (round-robin over N and
run, so the machine's noise hits all alike): the default skin with the partial refresh of the
neighbour list (``lmcb.engine.neighbours.PARTIAL_REFRESH``), the default skin rebuilt whenever the
fastest particle has used it (the list before the partial refresh), and skin 0 (a fresh search
at every step). Reported: particle-steps/s (the mean over a round's steps, the median over
rounds), steps per full rebuild, stale rows refreshed per step, the ratios, and the time of the
step's parts (``profile_scaling.instrument``: timers wrapped around them from outside, on
during the timed steps only).

Velocity fields (``--field``):

- ``random`` (the scene of ``bench_step.py``): random positions, velocities 0.1 (U - 1/2). The
  random positions are far from equilibrium: the pressure noise accelerates the gas for ~40 steps
  (``--warmup``), and the velocity is then a particle-scale noise (uncorrelated between
  neighbours) whose largest value grows with N (extreme values of N samples), so the fastest
  particle's displacement, which sets a global rebuild, grows with N;
- ``vortex``: a cubic lattice (N rounded to a cube) with a Taylor-Green vortex of Mach
  ``--mach``, a smooth subsonic flow: the largest speed is the field's, the same at every N.

    python benchmarks/bench_scaling.py [--sizes 1000 10000 100000 1000000] [--field random] [--rounds 2]
        [--steps 6] [--warmup 40] [--threads 1]

The defaults step N = 1e6 78 times (40 + 2 + 2 rounds x 3 runs x 6): 32 min measured on the loaded
machine of docs/design.md (~10 s per step of 1e6); about 4 min on the quiet one (estimated from
its 2 s per step, not measured). Writes benchmarks/out/bench_scaling[_FIELD].md
(the Markdown tables it prints).
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

#: The runs per N: (label, skin is the default, partial refresh).
RUNS = (("partial", True, True), ("global", True, False), ("skin0", False, False))


def vortex_simulation(n, skin, mach=0.1):
    """A cubic lattice of round(n^(1/3))^3 particles in the periodic unit box (h = 1.2 dx, cubic
    kernel, AV, eps = 1) with the Taylor-Green velocity v = A (sin x cos y cos z, -cos x sin y cos z, 0)
    (2 pi x etc.), A = ``mach`` c_s."""
    from lmcb.engine.particles import Particles
    from lmcb.engine.scheme import Physics
    from lmcb.engine.simulation import Simulation

    side = max(2, int(round(n ** (1 / 3))))
    g = (np.arange(side) + 0.5) / side
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    gamma = 5 / 3
    amp = mach * np.sqrt(gamma * (gamma - 1) * 1.0)
    x, y, z = (2 * np.pi * pos[:, d] for d in range(3))
    vel = np.zeros_like(pos)
    vel[:, 0] = amp * np.sin(x) * np.cos(y) * np.cos(z)
    vel[:, 1] = -amp * np.cos(x) * np.sin(y) * np.cos(z)
    physics = Physics(dim=3, kernel="cubic", periodic=True, box_lo=(0, 0, 0), box_hi=(1, 1, 1), gamma=gamma,
                      skin=skin)
    p = Particles(pos.shape[0], effects=physics.effects())
    p.add(pos, vel, 1.0 / pos.shape[0], 1.2 / side, 1.0, 1.0)
    return Simulation(physics, p)


def relaxed_field_simulations(n, skins, warmup, field="random", mach=0.1):
    """One run per skin of ``field``, all continuing bit-identically from one state after ``warmup`` steps."""
    from bench_skin import relaxed_simulations
    from lmcb.engine.particles import Particles
    from lmcb.engine.simulation import Simulation

    if field == "random":
        return relaxed_simulations(n, skins, warmup)
    if field != "vortex":
        raise ValueError(f"unknown field {field!r}")
    base = vortex_simulation(n, skins[0], mach)
    for _ in range(warmup):
        base.step()
    sims = {skins[0]: base}
    for skin in skins[1:]:
        p = Particles(base.p.capacity, effects=base.p.effects)
        for name in base.p.fields:
            getattr(p, name)[:] = getattr(base.p, name)
        p.n, p.next_id = base.p.n, base.p.next_id
        sims[skin] = Simulation(dataclasses.replace(base.physics, skin=skin), p, t0=base.t, initialise=False)
    return sims


def _copy(sim):
    """A deep copy of a simulation (its compiled modules shared: a module cannot be copied)."""
    shared = (sim.scheme.loops, sim.scheme.neighbour_module)
    return copy.deepcopy(sim, {id(m): m for m in shared})


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1_000, 10_000, 100_000, 1_000_000])
    ap.add_argument("--field", choices=("random", "vortex"), default="random")
    ap.add_argument("--mach", type=float, default=0.1, help="the vortex's amplitude / c_s")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--steps", type=int, default=6, help="timed steps per run and round (the same for every N)")
    ap.add_argument("--block", type=float, default=1.0, help="repeat a round's steps until they took this long (s)")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--warmup", type=int, default=40, help="steps before timing (the random start relaxes)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "out"))
    return ap


def prepare_runs(args, default_skin: float) -> tuple[dict, dict]:
    """The runs of ``RUNS`` for every N after the warm-up, keyed ``(n, label)``, and the repetitions per
    round of each N (enough for ``--block`` seconds, from a probe of two steps off the record)."""
    sims, reps = {}, {}
    for n in args.sizes:
        print(f"N = {n}: {args.warmup} steps of {args.field} flow ...", flush=True)
        relaxed = relaxed_field_simulations(n, (default_skin, 0.0), args.warmup, args.field, args.mach)
        for label, skinned, partial in RUNS:
            sim = relaxed[default_skin if skinned else 0.0]
            if label == "global":
                sim = _copy(sim)  # same state, its own list
            sim.scheme.neighbours.partial = partial
            sims[n, label] = sim
        t = time.perf_counter()
        probe = _copy(sims[n, "skin0"])  # first-call dispatch and the cost of a step, off the record
        probe.step()
        probe.step()
        del probe
        per_step = (time.perf_counter() - t) / 2
        reps[n] = max(1, min(50, int(args.block / max(per_step * args.steps, 1e-9))))
    return sims, reps


def timed_rounds(args, sims: dict, reps: dict, timing: dict) -> tuple[dict, dict, dict]:
    """``--rounds`` interleaved rounds over every run: per run the time of each step's parts (summed over
    rounds), the median seconds per step of each round, and the neighbour list's counters
    ``[evaluations, rebuilds, refreshes, refreshed rows]`` over the timed steps."""
    parts = {key: defaultdict(float) for key in sims}
    times = {key: [] for key in sims}
    counts = {key: [0, 0, 0, 0] for key in sims}  # evaluations, rebuilds, refreshes, refreshed rows
    for _ in range(args.rounds):
        for (n, label), sim in sims.items():
            trials = []
            for rep in range(reps[n]):
                run = sim if rep == reps[n] - 1 else _copy(sim)  # the last repetition advances the run
                nl = run.scheme.neighbours
                e0, b0, r0, w0 = nl.evaluations, nl.rebuilds, nl.refreshes, nl.refreshed_rows
                acc = defaultdict(float)
                timing["acc"] = acc
                t = time.perf_counter()
                for _ in range(args.steps):
                    run.step()
                trials.append((time.perf_counter() - t) / args.steps)
                timing["acc"] = None
            for part, seconds in acc.items():  # the last repetition's
                parts[n, label][part] += seconds / args.steps / sim.p.n
            parts[n, label]["total"] += trials[-1] / sim.p.n
            times[n, label].append(float(np.median(trials)))
            c = counts[n, label]
            c[0] += nl.evaluations - e0
            c[1] += nl.rebuilds - b0
            c[2] += nl.refreshes - r0
            c[3] += nl.refreshed_rows - w0
    return parts, times, counts


def rate_table(args, sims: dict, times: dict, counts: dict, default_skin: float, threads: int) -> list[str]:
    """The heading line and the table of particle-steps/s per N and run, steps per rebuild and the ratios."""
    ref = {n: sims[n, "skin0"] for n in args.sizes}
    same = all(np.array_equal(ref[n].p.pos[: ref[n].p.n], sims[n, label].p.pos[: sims[n, label].p.n])
               and np.array_equal(ref[n].p.acc[: ref[n].p.n], sims[n, label].p.acc[: sims[n, label].p.n])
               for n in args.sizes for label, _, _ in RUNS)
    rate = {key: sims[key].p.n / float(np.median(v)) for key, v in times.items()}
    last = args.sizes[-1]
    lines = [f"{threads} thread(s); field {args.field}"
             + (f" (Mach {args.mach:g})" if args.field == "vortex" else "")
             + f"; {args.warmup} steps, then {args.rounds} interleaved rounds of {args.steps} Courant steps per run "
             f"(repeated from a copy up to {args.block:g} s; medians); runs bit-identical: {same}", "",
             f"| N | mean nb | particle-steps/s, skin {default_skin:g} + partial refresh | steps per rebuild "
             f"| stale rows refreshed per step | particle-steps/s, skin {default_skin:g}, global rebuild | "
             "steps per rebuild | particle-steps/s, skin 0 | partial / global | partial / skin 0 | "
             f"partial vs N = {last:.0e} | global vs N = {last:.0e} |".replace("e+0", "e"),
             "|---" * 12 + "|"]
    for n in args.sizes:
        nl = sims[n, "partial"].scheme.neighbours
        e, b, r, w = counts[n, "partial"]
        eg, bg, _, _ = counts[n, "global"]
        np_ = sims[n, "partial"].p.n
        lines.append(
            f"| {np_:.2e} | {nl.pairs / np_:.1f} | {rate[n, 'partial']:.3g} | {e / max(b, 1):.1f} | "
            f"{w / max(e, 1) / np_:.2%} | {rate[n, 'global']:.3g} | {eg / max(bg, 1):.1f} | {rate[n, 'skin0']:.3g} | "
            f"{rate[n, 'partial'] / rate[n, 'global']:.2f} | {rate[n, 'partial'] / rate[n, 'skin0']:.2f} | "
            f"{rate[n, 'partial'] / rate[last, 'partial']:.2f} | {rate[n, 'global'] / rate[last, 'global']:.2f} |"
            .replace("e+0", "e"))
    return lines


def parts_table(args, sims: dict, parts: dict, part_names) -> list[str]:
    """The table of where the time goes: microseconds per particle-step of each part, per N and run."""
    lines = ["Where the time goes (us per particle-step, the timed steps of the last repetition of each round, "
             "summed over rounds / rounds; 'other' is the step's rest):", "",
             "| N | run | " + " | ".join(part_names) + " | other | total |", "|---" * (len(part_names) + 4) + "|"]
    for n in args.sizes:
        for label, _, _ in RUNS:
            acc = parts[n, label]
            other = acc["total"] - sum(acc[p] for p in part_names)
            lines.append(f"| {sims[n, label].p.n:.2e} | {label} | ".replace("e+0", "e")
                         + " | ".join(f"{1e6 * acc[p] / args.rounds:.3f}" for p in part_names)
                         + f" | {1e6 * other / args.rounds:.3f} | {1e6 * acc['total'] / args.rounds:.3f} |")
    return lines


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    import numba

    from lmcb.engine.neighbours import DEFAULT_SKIN

    if args.threads:
        numba.set_num_threads(args.threads)
    sims, reps = prepare_runs(args, DEFAULT_SKIN)
    from profile_scaling import PARTS, TIMING, instrument

    instrument()
    parts, times, counts = timed_rounds(args, sims, reps, TIMING)
    table = "\n".join(rate_table(args, sims, times, counts, DEFAULT_SKIN, numba.get_num_threads()) + [""]
                      + parts_table(args, sims, parts, PARTS))
    print(table)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / f"bench_scaling{'' if args.field == 'random' else '_' + args.field}.md").write_text(table + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
