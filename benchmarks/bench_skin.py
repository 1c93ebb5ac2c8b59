"""The Verlet skin of the neighbour list: which margin, what it saves, and what it costs.

One run, one process, on the scene of ``bench_step.py`` (3D periodic unit box, N random
particles, ~58 neighbours, cubic kernel, AV, velocities 0.1 (U - 1/2)), with real leapfrog
steps (the Courant step of the state, as a run takes them):

1. the whole step for each skin of ``--skins``: one simulation per skin, all continuing from
   the same state (after ``--warmup`` steps: the random start relaxes first), advanced in
   interleaved rounds (round-robin; the machine's noise hits all
   alike) so that every one sees the same flow. The runs are bit-identical whatever the skin
   (lmcb.engine.neighbours), so the columns compare exactly the same work. Reported: particle-steps/s
   (mean over a round's steps, median over rounds), relative to skin 0, evaluations per search;
2. the parts, at the default skin, timed on one state (medians of ``--repeats``): a search at
   the support alone (B0) and with the skin (Bs), the filter that makes the exact list from the
   candidates (F), and the density + force loops over the exact list and over the candidates.
   The last is what a list without the filter would cost at best (masking non-neighbours in
   every pair loop can only add to it); Bs / (B0 - F) is the life (evaluations) below which a
   skin list costs more than a fresh exact search, ``lmcb.engine.neighbours.MIN_LIFETIME``.

    python benchmarks/bench_skin.py [--n 100000] [--rounds 5] [--steps 6] [--warmup 40] [--threads 2]
"""
from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent

SKINS = (0.0, 0.1, 0.2, 0.3, 0.4, 0.6, 0.8, 1.0)


def bench_simulation(n, skin, seed=1, speed=0.1):
    """bench_step.py's scene: h = 1.2 N^(-1/3) (57.9 neighbours), eps = 1, velocities speed (U - 1/2)."""
    from lmcb.engine.particles import Particles
    from lmcb.engine.scheme import Physics
    from lmcb.engine.simulation import Simulation

    rng = np.random.default_rng(seed)
    pos = rng.random((n, 3))
    vel = speed * (rng.random((n, 3)) - 0.5)
    physics = Physics(dim=3, kernel="cubic", periodic=True, box_lo=(0, 0, 0), box_hi=(1, 1, 1), gamma=5 / 3,
                      skin=skin)
    p = Particles(n, effects=physics.effects())
    p.add(pos, vel, 1.0 / n, 1.2 / n ** (1 / 3), 1.0, 1.0)
    return Simulation(physics, p)


def relaxed_simulations(n, skins, warmup):
    """One run per skin, all continuing bit-identically from one state after ``warmup`` steps.

    Random positions are far from equilibrium: for ~40 steps the pressure noise accelerates
    the gas and the displacements per step double, then decay (measured, N = 2e4); a run's
    steady stepping starts after that. The first run is stepped, the others copy its state.
    """
    from lmcb.engine.particles import Particles
    from lmcb.engine.simulation import Simulation

    base = bench_simulation(n, skins[0])
    for _ in range(warmup):
        base.step()
    sims = {skins[0]: base}
    for skin in skins[1:]:
        p = Particles(base.p.capacity, effects=base.p.effects)
        for name in base.p.fields:
            getattr(p, name)[:] = getattr(base.p, name)
        p.n, p.next_id = base.p.n, base.p.next_id
        physics = dataclasses.replace(base.physics, skin=skin)
        sims[skin] = Simulation(physics, p, t0=base.t, initialise=False)
    return sims


def time_steps(sim, steps):
    """Mean wall time of ``steps`` Courant steps (a list's rebuilds fall on some steps only)."""
    t = time.perf_counter()
    for _ in range(steps):
        sim.step()
    return (time.perf_counter() - t) / steps


def _median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return float(np.median(times))


def parts(sim, skin, repeats):
    """Times of a search at the support (B0) and with the skin (Bs), the filter, and the pair loops."""
    from lmcb.engine import neighbours as nb

    p, sc = sim.p, sim.scheme
    n, support = p.n, sc.neighbours.support
    hmax = float(p.h[:n].max())
    lists = {}
    for margin in (0.0, skin):
        nl = nb.NeighbourList(3, support, n, True, np.zeros(3), np.ones(3), skin=margin)
        nl._choose_margin = lambda hmax, m=margin: m
        nl._build(p.pos, p.h, n, hmax)  # sizes the buffers
        lists[margin] = nl
    b0 = _median_time(lambda: lists[0.0]._build(p.pos, p.h, n, hmax), repeats)
    bs = _median_time(lambda: lists[skin]._build(p.pos, p.h, n, hmax), repeats)
    skinned = lists[skin]
    f = _median_time(lambda: skinned._filter(p.pos, p.h, n), repeats)
    exact = lists[0.0]

    def loops(nbr, nnb):
        sc.loops.density_summation(p.pos, p.mass, p.h, nbr, nnb, sc._every(n), sc.box, sc.qmin, p.rho, p.rho)
        sc.forces(p)

    # sc.forces reads the scheme's own list: point it at the one to time.
    own = sc.neighbours
    sc.neighbours = exact
    l_exact = _median_time(lambda: loops(exact.nbr, exact.nnb), repeats)
    cand = nb.NeighbourList(3, support, n)
    cand.nbr, cand.nnb = skinned.cand, skinned.ncand
    sc.neighbours = cand
    l_cand = _median_time(lambda: loops(skinned.cand, skinned.ncand), repeats)
    sc.neighbours = own
    return {"B0": b0, "Bs": bs, "F": f, "loops_exact": l_exact, "loops_candidates": l_cand,
            "pairs": exact.pairs, "candidates": skinned.candidates}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--steps", type=int, default=6)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--warmup", type=int, default=40, help="steps before timing (the random start relaxes)")
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--skins", type=float, nargs="+", default=list(SKINS))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "out"))
    args = ap.parse_args(argv)
    import numba

    from lmcb.engine.neighbours import DEFAULT_SKIN

    if args.threads:
        numba.set_num_threads(args.threads)
    skins = sorted(set(args.skins) | {0.0})
    sims = relaxed_simulations(args.n, skins, args.warmup)
    for sim in sims.values():
        sim.step()  # first-call dispatch
    times = {s: [] for s in skins}
    for _ in range(args.rounds):
        for s, sim in sims.items():
            times[s].append(time_steps(sim, args.steps))
    ref = sims[0.0]
    same = all(np.array_equal(ref.p.pos[: ref.p.n], sim.p.pos[: sim.p.n]) for sim in sims.values())
    base = float(np.median(times[0.0]))
    lines = [f"N = {args.n}, {numba.get_num_threads()} thread(s), after {args.warmup} steps, {args.rounds} interleaved "
             f"rounds of {args.steps} Courant steps (medians of round means); runs bit-identical across skins: {same}",
             "",
             "| skin (h) | particle-steps/s | vs skin 0 | evaluations per search | candidates / pairs |",
             "|---|---|---|---|---|"]
    for s in skins:
        nl = sims[s].scheme.neighbours
        t = float(np.median(times[s]))
        lines.append(f"| {s:g}{' (default)' if s == DEFAULT_SKIN else ''} | {args.n / t:.3g} | {base / t:.2f}x | "
                     f"{nl.evaluations / nl.rebuilds:.1f} | {nl.candidates / max(nl.pairs, 1):.2f} |")
    part = parts(sims[DEFAULT_SKIN] if DEFAULT_SKIN in sims else ref, DEFAULT_SKIN, args.repeats)
    breakeven = part["Bs"] / max(part["B0"] - part["F"], 1e-30)
    lines += ["", f"Parts at skin {DEFAULT_SKIN:g} (ms, medians of {args.repeats}; {part['pairs'] / args.n:.1f} "
                  f"neighbours, {part['candidates'] / args.n:.1f} candidates per particle):", "",
              "| search at support (B0) | search with skin (Bs) | filter (F) | density + forces, exact list | "
              "density + forces, candidates | life where a skin pays, Bs / (B0 - F) |", "|---|---|---|---|---|---|",
              f"| {1e3 * part['B0']:.1f} | {1e3 * part['Bs']:.1f} | {1e3 * part['F']:.1f} | "
              f"{1e3 * part['loops_exact']:.1f} | {1e3 * part['loops_candidates']:.1f} | {breakeven:.2f} |", "",
              f"Filter + loops over the exact list / loops over the candidates: "
              f"{(part['F'] + part['loops_exact']) / part['loops_candidates']:.2f}"]
    table = "\n".join(lines)
    print(table)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench_skin.md").write_text(table + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
