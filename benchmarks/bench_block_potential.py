"""What individual (block) time steps could save on a real case: an upper bound, measured.

Runs one grid case with the global step (as the engine does now) and, every ``--every`` steps,
takes each particle's own limit dt_i = min(Courant, force, orbital) — the quantities the global
step is the minimum of (``lmcb.engine.integrate.timestep_limits``, ``lmcb.engine.physics.external``). In a
power-of-two hierarchy (Gadget, Phantom: bin k holds dt_min 2^k <= dt_i) a particle is evaluated
once per 2^k substeps, so the force work of one largest step relative to the global step is

    W = sum_i 2^-k_i / N          (bins capped at the output interval ``dt_max``)

and 1/W is the speed-up the pair loops could get at best. Everything done for all particles at
every substep (drift, neighbour-list checks) and the time-step limiter that keeps neighbours
within a few bins of each other (Saitoh & Makino 2009, needed for the stream hitting the disc)
only lower it. Also reported: the share of particles each limit binds, and the bin occupancy.

    python benchmarks/bench_block_potential.py [--case cubic-const-av-g1.1-inviscid] [--profile quick]
        [--steps 6000] [--every 500]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def per_particle_limits(sim) -> tuple[np.ndarray, np.ndarray]:
    """(dt_i, index of the binding limit: 0 Courant, 1 force, 2 orbital) of the live particles."""
    from lmcb.engine.integrate import timestep_limits
    from lmcb.engine.physics.external import orbital_timestep

    p, ph = sim.p, sim.physics
    n = p.n
    dtc, dtf = np.empty(n), np.empty(n)
    timestep_limits(p.hdt, p.vsig, p.acc, p.divv, p.eint, p.deint, p.vrate, n, ph.c_cfl, ph.c_force, ph.c_visc,
                    dtc, dtf)
    dto = np.full(n, np.inf)
    b = sim.binary
    if b is not None or ph.point_mass is not None:
        m1, m2, a = (b.m1, b.m2, b.separation) if b is not None else (ph.point_mass, 0.0, 0.0)
        for i in range(n):
            dto[i] = orbital_timestep(p.pos[i:i + 1], 1, m1, m2, a, ph.c_force)
    limits = np.stack([dtc[:n], dtf[:n], dto])
    return limits.min(axis=0), limits.argmin(axis=0)


def block_work(dt_i: np.ndarray, dt_cap: float) -> tuple[float, np.ndarray]:
    """(W, bin occupancy) of a power-of-two hierarchy above the smallest step."""
    dmin = dt_i.min()
    k = np.floor(np.log2(np.minimum(dt_i, max(dt_cap, dmin)) / dmin)).astype(int)
    return float(np.mean(2.0 ** -k)), np.bincount(k) / k.size


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", default="cubic-const-av-g1.1-inviscid")
    ap.add_argument("--profile", default="quick")
    ap.add_argument("--steps", type=int, default=6000)
    ap.add_argument("--every", type=int, default=500)
    args = ap.parse_args(argv)

    from lmcb.engine import scene as scene_mod
    from lmcb.engine.domain import Accounting
    from lmcb.study.grid import Grid
    from lmcb.engine.run import Run, effects_from_scene, particles_from_scene, physics_from_scene
    from lmcb.engine.simulation import Simulation

    grid = Grid.load(ROOT / "experiments" / "grid.yaml")
    scene = scene_mod.validate(scene_mod.load_yaml(grid.scene_yaml(args.case, args.profile)))
    physics = physics_from_scene(scene)
    run = Run(scene, Path("/nonexistent"))  # only for its step settings; writes nothing
    sim = Simulation(physics, particles_from_scene(scene, physics), t0=scene["time"]["t_start"],
                     dt_max=run._dt_max(), effects=effects_from_scene(scene, physics, Accounting()),
                     dt_empty=run._dt_empty(physics))
    dt_cap = run._dt_max()
    print(f"{args.case} at profile {args.profile}: {args.steps} global steps, sampled every {args.every}")
    print(f"{'t':>7} {'N':>6} {'dt_min':>9} {'dt_med':>9} {'1/W':>6}  binding (courant force orbital)  "
          "bins k = 0, 1, 2, ...")
    speedups, start = [], time.perf_counter()
    for step in range(args.steps):
        if step % args.every == 0 and sim.p.n > 1:
            dt_i, which = per_particle_limits(sim)
            w, occupancy = block_work(dt_i, dt_cap)
            share = np.bincount(which, minlength=3) / which.size
            speedups.append(1.0 / w)
            print(f"{sim.t:7.3f} {sim.p.n:6d} {dt_i.min():9.3g} {np.median(dt_i):9.3g} {1 / w:6.2f}  "
                  f"{share[0]:6.2f} {share[1]:6.2f} {share[2]:6.2f}    "
                  + " ".join(f"{x:.3f}" for x in occupancy), flush=True)
        sim.step()
    print(f"median 1/W over the samples: {np.median(speedups):.2f} (range {min(speedups):.2f} - {max(speedups):.2f}); "
          f"{time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
