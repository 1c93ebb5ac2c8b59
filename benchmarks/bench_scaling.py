"""Particle-steps per second of the engine's whole step from N = 1e3 to 1e6 (issue 7: flat in N).

The scene of ``bench_step.py`` (3D periodic unit box, N random particles, h = 1.2 N^(-1/3):
~58 neighbours, cubic kernel, constant h, AV), stepped as a run steps it (Courant leapfrog
steps, the neighbour list kept across steps; timed after ``--warmup`` steps, when the random
start has relaxed), with the default skin and with skin 0 (a fresh
search every step). Every N gets its own pair of runs; all are advanced in interleaved rounds
(round-robin over N and skin, so the machine's noise hits all alike); a round gives each run
enough steps for about ``--block`` seconds. Reported: particle-steps/s (the mean over a
round's steps, the median over rounds), steps per neighbour search, and the reuse gain.

    python benchmarks/bench_scaling.py [--sizes 1000 10000 100000 1000000] [--rounds 3] [--warmup 40] [--threads 2]

Writes benchmarks/out/bench_scaling.md (the Markdown table it prints).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1_000, 10_000, 100_000, 1_000_000])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--block", type=float, default=4.0, help="seconds of steps per run and round (about)")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--warmup", type=int, default=40, help="steps before timing (the random start relaxes)")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "out"))
    args = ap.parse_args(argv)
    import numba

    from bench_skin import relaxed_simulations
    from engine.neighbours import DEFAULT_SKIN

    if args.threads:
        numba.set_num_threads(args.threads)
    skins = (DEFAULT_SKIN, 0.0)
    sims, steps = {}, {}
    for n in args.sizes:
        print(f"N = {n}: {args.warmup} steps of relaxation ...", flush=True)
        for skin, sim in relaxed_simulations(n, skins, args.warmup).items():
            t = time.perf_counter()
            sim.step()  # first-call dispatch, and a first estimate of the step's cost
            sim.step()
            sims[n, skin] = sim
        steps[n] = max(6, int(args.block / max((time.perf_counter() - t) / 2, 1e-6)))
    times = {key: [] for key in sims}
    counts = {key: [0, 0] for key in sims}
    for _ in range(args.rounds):
        for (n, skin), sim in sims.items():
            nl = sim.scheme.neighbours
            e0, b0 = nl.evaluations, nl.rebuilds
            t = time.perf_counter()
            for _ in range(steps[n]):
                sim.step()
            times[n, skin].append((time.perf_counter() - t) / steps[n])
            counts[n, skin][0] += nl.evaluations - e0
            counts[n, skin][1] += nl.rebuilds - b0
    lines = [f"{numba.get_num_threads()} thread(s); after {args.warmup} steps, medians of {args.rounds} interleaved rounds "
             f"(about {args.block:g} s of Courant steps per run and round); 3D periodic box, cubic kernel, AV, random "
             "positions", "",
             f"| N | mean nb | particle-steps/s, skin {DEFAULT_SKIN:g} | steps per search | particle-steps/s, skin 0 | "
             "gain from reuse | vs N = " + f"{args.sizes[-1]:.0e}".replace("+0", "") + " (skin) |",
             "|---|---|---|---|---|---|---|"]
    rate = {key: key[0] / float(np.median(v)) for key, v in times.items()}
    for n in args.sizes:
        nl = sims[n, DEFAULT_SKIN].scheme.neighbours
        e, b = counts[n, DEFAULT_SKIN]
        lines.append(f"| {n:.0e} | {nl.pairs / n:.1f} | {rate[n, DEFAULT_SKIN]:.3g} | {e / max(b, 1):.1f} | "
                     f"{rate[n, 0.0]:.3g} | {rate[n, DEFAULT_SKIN] / rate[n, 0.0]:.2f}x | "
                     f"{rate[n, DEFAULT_SKIN] / rate[args.sizes[-1], DEFAULT_SKIN]:.2f} |".replace("e+0", "e"))
    table = "\n".join(lines)
    print(table)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_scaling.md").write_text(table + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
