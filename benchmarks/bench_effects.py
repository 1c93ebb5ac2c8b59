"""What each effect costs when on, and that it costs nothing when off (user demand 3).

For one 3D scene (cubic kernel, constant h, periodic box, N random particles, about 58
neighbours) the whole step is timed for every variant below, in one run and interleaved
(round-robin, median of the rounds) so that the machine's noise hits all alike:

- ``minimal``: no dissipation, no curl — the baseline;
- each effect on by itself (``av``, ``curl``);
- ``av, alpha = beta = 0``: the AV code compiled in but doing nothing, which is what an
  effect that is "off" would cost if the step were not specialised at compile time.

An effect that is off is compiled out, so its variant *is* the baseline; the table shows
the cost of each effect when on, and the cost that the specialisation saves.

    python benchmarks/bench_effects.py [--n 50000] [--rounds 5] [--steps 4]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

VARIANTS = {
    "minimal (all off)": dict(dissipation="none", curl=False),
    "av on": dict(dissipation="av", curl=False),
    "curl on": dict(dissipation="none", curl=True),
    "av on, alpha = beta = 0 (runtime off)": dict(dissipation="av", curl=False, alpha=0.0, beta=0.0),
}


def _simulation(n, options):
    from lmcb.engine.particles import Particles
    from lmcb.engine.scheme import Physics
    from lmcb.engine.simulation import Simulation

    rng = np.random.default_rng(1)
    pos = rng.random((n, 3))
    vel = 0.1 * (rng.random((n, 3)) - 0.5)
    h = 1.2 / n ** (1 / 3)
    physics = Physics(dim=3, kernel="cubic", periodic=True, box_lo=(0, 0, 0), box_hi=(1, 1, 1), **options)
    p = Particles(n, effects=physics.effects())
    p.add(pos, vel, 1.0 / n, h, 1.0, 1.0)
    sim = Simulation(physics, p)
    sim.step(1e-4 * h)
    return sim, 1e-4 * h


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=50_000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=4)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "out"))
    args = ap.parse_args(argv)
    sims = {name: _simulation(args.n, opts) for name, opts in VARIANTS.items()}
    times = {name: [] for name in VARIANTS}
    for _ in range(args.rounds):
        for name, (sim, dt) in sims.items():
            t = time.perf_counter()
            for _ in range(args.steps):
                sim.step(dt)
            times[name].append((time.perf_counter() - t) / args.steps)
    base = float(np.median(times["minimal (all off)"]))
    lines = [f"N = {args.n}, cubic, constant h, periodic; median of {args.rounds} interleaved rounds of "
             f"{args.steps} steps", "",
             "| variant | ns per particle-step | vs minimal |", "|---|---|---|"]
    for name in VARIANTS:
        t = float(np.median(times[name]))
        lines.append(f"| {name} | {1e9 * t / args.n:.0f} | {100 * (t / base - 1):+.1f} % |")
    table = "\n".join(lines)
    print(table)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_effects.md").write_text(table + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
