"""Where the step's time goes as N grows (issue 7: why particle-steps/s falls from 1e3 to 1e6).

The run of ``bench_scaling.py`` (its scene, relaxed for ``--warmup`` steps, default skin), with
wall-clock timers wrapped around the step's parts from the outside (the engine carries no timing
code, so timing costs nothing when off): the locality check/sort, the reuse test, the rebuild
(search), the filter, density, forces (EoS + pair force loop), the integrator's kicks, the time
step and the health check. Reported per N: steps per search, microseconds per particle and step
for each part, and the flow's statistics that set the list's life (the largest and the rms
displacement per step in units of h, the velocity's max/rms).

    python benchmarks/profile_scaling.py [--sizes 1000 10000 100000 1000000] [--steps 12] [--warmup 40]
"""
from __future__ import annotations

import argparse
import sys
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

PARTS = ("sort", "reuse", "rebuild", "filter", "density", "forces", "integrate", "dt", "health")


#: Where the timers add: ``TIMING["acc"]`` (a dict part -> seconds), or None (not timing).
TIMING = {"acc": None}


def instrument():
    """Wrap the parts of every simulation's step with timers (class attributes, once per process).

    The wrappers add into ``TIMING["acc"]`` when it is set; deep copies of a simulation are
    timed alike (the wrappers are on the classes, not on the objects).
    """
    import lmcb.engine.simulation as simmod
    from lmcb.engine.neighbours import NeighbourList
    from lmcb.engine.scheme import Scheme
    from lmcb.engine.simulation import Simulation

    if getattr(NeighbourList, "_timed", False):
        return

    def timed(name, fn):
        def wrapper(*a, **k):
            t = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                acc = TIMING["acc"]
                if acc is not None:
                    acc[name] += time.perf_counter() - t
        return wrapper

    for cls, attr, name in ((NeighbourList, "_locality_order", "sort"), (NeighbourList, "_reusable", "reuse"),
                            (NeighbourList, "_build", "rebuild"), (NeighbourList, "_filter", "filter"),
                            (Scheme, "density", "density"), (Scheme, "forces", "forces"),
                            (Simulation, "next_dt", "dt"), (Simulation, "check_health", "health")):
        setattr(cls, attr, timed(name, getattr(cls, attr)))
    for attr in ("kick_drift_predict", "final_kick"):
        setattr(simmod, attr, timed("integrate", getattr(simmod, attr)))
    NeighbourList._timed = True


def _load_filter(sim):
    """Load the filter from numba's cache (a run whose relaxation never kept a skin list has not called it)."""
    from lmcb.engine.neighbours import filter_neighbours

    nl = sim.scheme.neighbours
    cand = np.zeros((2, 2), dtype=np.int32)
    filter_neighbours(np.zeros((2, 3)), np.ones(2), 2, nl.support, nl.periodic, nl.box, cand,
                      np.zeros(2, dtype=np.int32), cand.copy(), np.zeros(2, dtype=np.int32))


def flow_stats(sim, dt):
    p = sim.p
    n = p.n
    v = np.linalg.norm(p.vel[:n], axis=1)
    step = v * dt / p.h[:n]
    return {"max_disp": float(step.max()), "rms_disp": float(np.sqrt(np.mean(step**2))),
            "vmax_over_rms": float(v.max() / np.sqrt(np.mean(v**2))), "vrms": float(np.sqrt(np.mean(v**2)))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", type=int, nargs="+", default=[1_000, 10_000, 100_000, 1_000_000])
    ap.add_argument("--steps", type=int, default=12)
    ap.add_argument("--warmup", type=int, default=40)
    ap.add_argument("--skin", type=float, default=None)
    ap.add_argument("--field", default="random", help="bench_scaling.py's velocity field")
    ap.add_argument("--no-partial", action="store_true", help="rebuild the whole list when the global test fails")
    args = ap.parse_args(argv)
    import numba

    from bench_scaling import relaxed_field_simulations
    from lmcb.engine.neighbours import DEFAULT_SKIN

    skin = DEFAULT_SKIN if args.skin is None else args.skin
    rows = []
    for n in args.sizes:
        sim = relaxed_field_simulations(n, (skin,), args.warmup, args.field)[skin]
        sim.step()  # dispatch
        _load_filter(sim)
        acc = defaultdict(float)
        instrument()
        sim.scheme.neighbours.partial = not args.no_partial
        TIMING["acc"] = acc
        nl = sim.scheme.neighbours
        e0, b0 = nl.evaluations, nl.rebuilds
        t = time.perf_counter()
        for _ in range(args.steps):
            sim.step()
        total = time.perf_counter() - t
        TIMING["acc"] = None
        stats = flow_stats(sim, sim.last_dt)
        rows.append((n, (nl.evaluations - e0) / max(nl.rebuilds - b0, 1), total, dict(acc), stats,
                     nl.candidates / max(nl.pairs, 1)))
        print(n, rows[-1], flush=True)
    lines = [f"{numba.get_num_threads()} thread(s), skin {skin:g}, field {args.field}, after {args.warmup} steps, "
             f"{args.steps} steps; us per particle-step", "",
             "| N | steps/search | " + " | ".join(PARTS) + " | other | total | max disp/step (h) | rms disp/step (h) "
             "| vmax/vrms |",
             "|---" * (len(PARTS) + 7) + "|"]
    for n, life, total, acc, st, _ in rows:
        scale = 1e6 / (n * args.steps)
        other = total - sum(acc.values())  # the parts are disjoint calls
        lines.append(f"| {n:.0e} | {life:.1f} | " + " | ".join(f"{acc.get(k, 0.0) * scale:.3f}" for k in PARTS)
                     + f" | {other * scale:.3f} | {total * scale:.3f} | {st['max_disp']:.4f} | {st['rms_disp']:.4f} "
                     f"| {st['vmax_over_rms']:.1f} |")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
