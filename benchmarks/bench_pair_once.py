"""Pair throughput of the force loop: each pair once (``forces_once``) against the gather form (``forces``).

For each configuration the same particles, the same exact neighbour list and the same physics are
evaluated by both loops, interleaved round by round (the machine is shared and noisy: only ratios
measured side by side mean anything), and the C reference of ../shared/bench/ (gather only, cubic,
~58 neighbours, its own random box) is timed in the same run as the day's yardstick. Throughput is
in i -> j pair interactions per second (sum of the neighbour counts / time), the references' unit:
the once form delivers the same interactions with half the pair evaluations.

Configurations (``--config``, repeatable; default: all):

- ``cubic``: W3, constant h, AV, N random particles in a periodic unit box, ~58 neighbours (as the
  references);
- ``erf``: Werf, constant h, AV, the same box, ~460 neighbours (Werf's 4 h support at the paper's h);
- ``KERNEL+EFFECT``: the same with an effect on, e.g. ``erf+refine`` (A.37-A.39 with the conservative
  force, whose Shepard-sum pass is timed with the loop), ``erf+refine+a39`` (A.39 as written),
  ``erf+xsph``, or another dissipation, ``erf+refine+eos_damping`` (its extra div v pass is once too);
- ``from:RUN_DIR``: a run's checkpoint (its scene, particles and state), e.g. a binary disc case.

    python benchmarks/bench_pair_once.py [--n 20000] [--rounds 5] [--config cubic --config erf
        --config from:results/quick/erf-const-av-g1.1-inviscid] [--threads 1] [--publish FILE:BLOCK]
"""
from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

#: Neighbours per particle of the box configurations: the references' ~58 for W3; Werf's at the paper's
#: h = 0.01 and stream density (N_n ~ 460 in the disc, docs/physics.md).
BOX_NEIGHBOURS = {"cubic": 57.9, "erf": 460.0}


def box_state(config: str, n: int, seed: int = 1):
    """Physics and particles of a periodic unit box of n random particles with ``BOX_NEIGHBOURS``;
    ``config`` is a kernel name with effects turned on after it (``erf+refine``, ``erf+xsph``) or a
    dissipation of ``DISSIPATIONS`` (``erf+refine+eos_damping``)."""
    from lmcb.engine.kernels import get_kernel
    from lmcb.engine.scheme import DISSIPATIONS, Physics

    from lmcb.engine.particles import Particles

    kernel, *effects = config.split("+")
    support = get_kernel(kernel).support
    h = (BOX_NEIGHBOURS[kernel] * 3.0 / (4.0 * np.pi * n)) ** (1.0 / 3.0) / support
    dissipation = next((e for e in effects if e in DISSIPATIONS), "av")
    gradient = "a39" if "a39" in effects else "conservative"
    ph = Physics(kernel=kernel, dissipation=dissipation, periodic=True, curl=False, gamma=5.0 / 3.0,
                 refine_gradient=gradient,
                 **{effect: True for effect in effects if effect not in DISSIPATIONS and effect != "a39"})
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.0, 1.0, (n, 3))
    vel = 0.1 * rng.normal(size=(n, 3))
    p = Particles(n, effects=ph.effects())
    p.add(pos, vel, 1.0 / n, h, 1.0, 1.0)
    p.vpred[:n] = vel
    p.epred[:n] = 1.0
    return ph, p


def checkpoint_state(run_dir: Path):
    """Physics and particles of the latest checkpoint of a run directory."""
    import h5py

    from lmcb.engine import scene as scene_mod
    from lmcb.engine.assemble import physics_from_scene
    from lmcb.engine.particles import Particles

    scene = scene_mod.validate(scene_mod.load_yaml((run_dir / "scene.yaml").read_text()))
    ph = physics_from_scene(scene)
    with h5py.File(run_dir / "checkpoint.h5", "r") as f:
        n = int(f.attrs["n"])
        arrays = {name: f["particles"][name][...] for name in f["particles"]}
    p = Particles(n, effects=ph.effects())
    p.add(arrays["pos"], arrays["vel"], arrays["mass"], arrays["h"], arrays["rho"], arrays["eint"])
    for name in ("vpred", "epred", "rhopred", "divv", "curlv", "alpha", "alphapred"):
        if name in arrays and name in p.fields:
            getattr(p, name)[:n] = arrays[name]
    return ph, p


def measure(ph, p, rounds: int) -> dict:
    """Seconds per force evaluation of each loop (median over rounds) and the pairs evaluated."""
    from dataclasses import replace

    from lmcb.engine.scheme import Scheme

    schemes = {loop: Scheme(replace(ph, pair_loop=loop), capacity=p.capacity) for loop in ("gather", "once")}
    for scheme in schemes.values():
        scheme.derivatives(p)  # lists, density, compile
        scheme.forces(p)
    pairs = int(p.nnb[: p.n].sum())
    times = {loop: [] for loop in schemes}
    reps = max(1, int(2e7 // max(pairs, 1)))  # ~1 s of work per round on this kind of machine
    for _ in range(rounds):
        for loop, scheme in schemes.items():
            start = time.perf_counter()
            for _ in range(reps):
                scheme.forces(p)
            times[loop].append((time.perf_counter() - start) / reps)
    sec = {loop: statistics.median(t) for loop, t in times.items()}
    return {"n": p.n, "neighbours": pairs / p.n, "pairs": pairs, "gather_s": sec["gather"], "once_s": sec["once"],
            "gather_pairs_per_s": pairs / sec["gather"], "once_pairs_per_s": pairs / sec["once"],
            "ratio": sec["gather"] / sec["once"], "pair_once": schemes["once"].physics.pair_once}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=20000, help="particles of the box configurations")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--config", action="append", help="cubic, erf, erf+refine, ... or from:RUN_DIR (repeatable)")
    parser.add_argument("--threads", type=int, default=1, help="numba threads (the runs use 1 each, two at once)")
    parser.add_argument("--publish", metavar="FILE:BLOCK", help="write benchmarks/results/BLOCK.md and the "
                        "generated block BLOCK of FILE")
    args = parser.parse_args(argv)
    import numba

    numba.set_num_threads(args.threads)
    from bench_step import run_c_reference

    rows = []
    for config in args.config or ["cubic", "erf", "erf+refine"]:
        if config.startswith("from:"):
            run_dir = Path(config[5:])
            ph, p = checkpoint_state(run_dir)
            label = f"{run_dir.name} (checkpoint)"
        else:
            ph, p = box_state(config, args.n)
            label = f"{config} box, N = {args.n}"
        print(f"measuring {label} ...", flush=True)
        rows.append((label, ph.kernel, measure(ph, p, args.rounds)))
    with tempfile.TemporaryDirectory() as tmp:
        ref = run_c_reference(args.n, 3, args.threads, Path(tmp))
    lines = ["| configuration | kernel | N | neighbours | gather [pairs/s] | once [pairs/s] | once / gather |",
             "|---|---|---:|---:|---:|---:|---:|"]
    for label, kernel, m in rows:
        lines.append(f"| {label} | {kernel} | {m['n']} | {m['neighbours']:.0f} | {m['gather_pairs_per_s']:.3g} | "
                     f"{m['once_pairs_per_s']:.3g} | {m['ratio']:.2f} |")
    if ref:
        lines.append(f"| C reference (`sph_ref.c`, gather), N = {args.n} | cubic | {args.n} | {ref.get('mean_nb', 0):.0f} "
                     f"| {ref['force_pairs_per_s']:.3g} | | |")
    print("\n".join(lines))
    if args.publish:
        from publishing import publish

        publish(args.publish, lines, "bench_pair_once.py", sys.argv[1:] if argv is None else argv,
                f"{args.threads} numba thread(s), {args.rounds} interleaved rounds, medians")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
