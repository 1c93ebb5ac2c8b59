"""Which limit sets a run's time steps, and what deeper block levels could save.

Reads a run's latest checkpoint and splits each particle's step into the limits of SPEC §3
(``lmcb.engine.simulation.Simulation.particle_dt``): Courant C_cfl h/v_sig, density change
C_cfl/|div v|, cooling C_cfl eps/|deps/dt|, viscous C_v / vrate (the rate of the viscous pair
terms, ``velocity_gradient``), force C_f sqrt(h/|a|) and, in a
binary or about a point mass, orbital C_orb/Omega_K about each mass. It reports how many
particles each limit sets and the spread of their steps, then the work per unit time the per-particle
steps imply with L block levels (each particle at its own step rounded down to a power of two of
the shortest, capped at the cycle 2^L of it): the ratio between L and a deeper L bounds what more
levels can save (the neighbour rule, steps within 4x of a neighbour's, only adds steps), and the
same work without one limit what that limit costs. Beside it,
the run's own evaluations by depth below the cycle (record.json's ``evaluations_by_depth``).

    python benchmarks/step_limits.py RUN_DIR [--levels 4 6 8 12] [--json] [--publish FILE:BLOCK]

The run directory is read, not changed.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

LIMITS = ("courant", "div_v", "cooling", "viscous", "force", "orbital")


def step_limits(run_dir) -> dict:
    import h5py

    from lmcb.engine.physics.external import orbital_timesteps
    from lmcb.engine.run import load_checkpoint

    run_dir = Path(run_dir)
    sim = load_checkpoint(run_dir)  # the state a resume starts from, every field its physics derives
    ph, q, n = sim.physics, sim.p, sim.p.n
    c_cfl, c_force, c_visc = ph.c_cfl, ph.c_force, ph.c_visc
    with h5py.File(run_dir / "checkpoint.h5", "r") as f:
        t = float(f["clock"].attrs["t"])
        counters = f["loop/block_counters"][()] if "loop/block_counters" in f else np.zeros(0, np.int64)
    p = {k: getattr(q, k)[:n] for k in ("hdt", "vsig", "acc", "divv", "eint", "deint", "nu", "vrate", "mixlen", "cs")
         if getattr(q, k, None) is not None}
    h = p["hdt"]
    vrate = p.get("vrate", np.zeros(0))
    orbital = np.full(n, np.inf)  # the engine's own C_orb / Omega_K about each mass, alone
    if sim.binary is not None:
        orbital_timesteps(q.pos, np.arange(n), sim.binary.m1, sim.binary.m2, sim.binary.separation, ph.orbit_factor,
                          orbital)
    elif ph.point_mass is not None:
        orbital_timesteps(q.pos, np.arange(n), ph.point_mass, 0.0, 0.0, ph.orbit_factor, orbital)
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.vstack([
            np.where(p["vsig"] > 0, c_cfl * h / p["vsig"], np.inf),
            np.where(p["divv"] != 0, c_cfl / np.abs(p["divv"]), np.inf),
            np.where(p["deint"] < 0, -c_cfl * p["eint"] / p["deint"], np.inf),
            np.where(vrate > 0, c_visc / vrate, np.inf) if vrate.shape[0] == n else np.full(n, np.inf),
            np.where(np.linalg.norm(p["acc"], axis=1) > 0, c_force * np.sqrt(h / np.linalg.norm(p["acc"], axis=1)), np.inf),
            orbital,
        ])
    dt = terms.min(axis=0)
    # the engine's own reading of the same state (Simulation.particle_dt): the split must agree with it
    assert np.allclose(dt, sim.particle_dt(np.arange(n)), rtol=1e-12), "the split of the limits disagrees with the engine's"
    setter = terms.argmin(axis=0)
    rows = []
    for k, name in enumerate(LIMITS):
        own = dt[setter == k]
        rows.append({"limit": name, "particles": int(own.size),
                     "dt_p10": float(np.percentile(own, 10)) if own.size else None,
                     "dt_median": float(np.median(own)) if own.size else None})
    shortest = dt.min()

    def work(levels, without=None):
        """Steps per unit time per particle, the cycle 2^levels of the shortest step (of the limits
        but ``without``)."""
        own = np.delete(terms, LIMITS.index(without), axis=0).min(axis=0) if without else dt
        depth = np.floor(np.log2(own / own.min()))
        return float(np.mean(1.0 / (own.min() * 2.0 ** np.minimum(depth, levels))))

    # the steps the engine plans for the next cycle: its stiff margin, caps and neighbour rule on top
    planned = float(np.mean(1.0 / next_steps(sim))) if sim.blocks is not None else None
    viscous = setter == LIMITS.index("viscous")
    what_sets_nu = {k: float(np.median(p[k][viscous])) for k in ("nu", "vrate", "mixlen", "cs")
                    if viscous.any() and k in p and p[k].shape[0] == n}
    by_depth = counters[4:]
    last = int(np.flatnonzero(by_depth)[-1]) + 1 if by_depth.any() else 0
    return {"run": str(run_dir), "t": t, "n": n, "c_cfl": c_cfl, "c_force": c_force, "c_visc": c_visc,
            "c_orbit": ph.orbit_factor if np.isfinite(orbital).any() else None, "block_levels": ph.block_levels, "limits": rows, "dt_shortest": float(shortest),
            "work": work, "planned": planned, "viscous_medians": what_sets_nu, "evaluations_by_depth": by_depth[:last].tolist()}


def next_steps(sim) -> np.ndarray:
    """The step each particle takes next: the global step, or under block steps its level in the
    next cycle as the engine plans it (``BlockCycle.plan_levels``: stiff margin, caps, neighbours)."""
    from lmcb.engine.blocksteps import TICK_BITS

    p, n = sim.p, sim.p.n
    cycle = sim.next_dt()
    if sim.blocks is None:
        return np.full(n, cycle)
    delta = cycle / (1 << TICK_BITS)
    kept = p.level[:n].copy()
    term = sim.physics.term
    sim.blocks.plan_levels(sim, delta, sim.stiff_caps, term.stiff_rows if term.stiff else None)
    steps = delta * 2.0 ** p.level[:n]
    p.level[:n] = kept
    return steps


def report(r, levels) -> list[str]:
    """The two tables and the run's work by depth, as Markdown lines."""
    fmt = (lambda x: "-" if x is None else f"{x:.3g}")
    lines = [f"`{r['run']}` at t = {r['t']:.4g}: N = {r['n']}, C_cfl = {r['c_cfl']}, C_f = {r['c_force']}, "
             f"C_v = {r['c_visc']}" + (f", C_orb = {r['c_orbit']:.4g}" if r["c_orbit"] else "")
             + f", {r['block_levels']} block levels.", "",
             "| limit | particles it sets | their dt, 10th percentile | median |", "|---|---|---|---|"]
    lines += [f"| {row['limit']} | {row['particles']} | {fmt(row['dt_p10'])} | {fmt(row['dt_median'])} |"
              for row in r["limits"]]
    if r["viscous_medians"]:
        lines += ["", "Where the viscous limit sets the step, the medians of " + ", ".join(
            f"{ {'nu': 'nu', 'mixlen': 'the mixing length l', 'cs': 'c_s'}[k]} {v:.3g}"
            for k, v in r["viscous_medians"].items()) + " (code units)."]
    base = r["work"](levels[0])
    lines += ["", f"Steps per particle per unit time with L block levels (each particle at its own step rounded "
              f"down to a power of two of the shortest, {r['dt_shortest']:.3g}, capped at the cycle):", "",
              f"| L | steps | ratio to L = {levels[0]} |", "|---|---|---|"]
    lines += [f"| {lv} | {r['work'](lv):.4g} | {r['work'](lv) / base:.3f} |" for lv in levels]
    for name in LIMITS:
        if any(row["limit"] == name and row["particles"] for row in r["limits"]):
            w = r["work"](levels[0], without=name)
            lines.append(f"| {levels[0]}, without the {name} limit | {w:.4g} | {w / base:.3f} |")
    if r["planned"] is not None:
        own = r["work"](r["block_levels"])
        lines += ["", f"The engine's plan of the next cycle at L = {r['block_levels']} (the own steps above, then a level "
                  "lower where the damped EoS sets the limit, its caps, and every step within 4x of its neighbours', "
                  f"2x beside a damped one): {r['planned']:.4g} steps per particle per unit time, "
                  f"{r['planned'] / own:.2f}x the own steps at that L."]
    ev = np.asarray(r["evaluations_by_depth"], dtype=float)
    if ev.size:
        share = ", ".join(f"{d}: {x / ev.sum():.1%}" for d, x in enumerate(ev))
        lines += ["", f"The run's evaluations by depth below the cycle (0 = the cycle's length): {share}."]
    return lines


def main(argv=None) -> None:
    import sys

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("--levels", type=int, nargs="+", default=[4, 6, 8, 12])
    ap.add_argument("--json", action="store_true", help="also print the numbers as one JSON line")
    ap.add_argument("--publish", metavar="FILE:BLOCK",
                    help="write the tables to benchmarks/results/BLOCK.md and FILE's generated block BLOCK")
    a = ap.parse_args(argv)
    try:
        r = step_limits(a.run_dir)
    except FileNotFoundError as exc:
        raise SystemExit(f"step_limits.py: {exc}") from None
    lines = report(r, a.levels)
    print("\n".join(lines))
    if a.json:
        print(json.dumps({k: v for k, v in r.items() if k != "work"}))
    if a.publish:
        from publishing import publish

        publish(a.publish, lines, "step_limits.py", sys.argv[1:] if argv is None else list(argv),
                "the limits evaluated on the run's checkpoint (no time step taken)")


if __name__ == "__main__":
    main()
