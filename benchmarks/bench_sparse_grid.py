"""The sparse cell grid against the dense one with grown cells, on a disc in a large box.

A binary's disc and stream fill a small part of their bounding box: the dense grid's budget
(``MAX_CELLS_PER_PARTICLE`` cells per particle) then makes its cells several search radii wide,
and the gather tests hundreds of candidates per neighbour. ``plan_grid(..., sparse_ok=True)``
keeps the cells at the search radius and stores the occupied ones only (``bin_occupied``,
``column_runs``, ``gather_half``). This times one exact list build (skin 0, what the
binary does at nearly every step) both ways in one process, alternating, best of ``--repeats``,
and checks that both give the same list row for row.

The set: ``--snapshot`` (a Gadget-layout HDF5 snapshot of a run, e.g. the paper-profile binary's
``results/paper/<case>/snapshots/snap_00012.h5``), or by default a synthetic thin ring (radius
0.3-0.5, vertical scale 0.004) with 0.1 % strays up to 1 away, h = 0.005: the paper profile's
constant-h cubic disc.

    python benchmarks/bench_sparse_grid.py [--n 10000 100000] [--snapshot FILE] [--repeats 15] [--threads 2]
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def ring(n, seed=1):
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.3, 0.5, n)
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    pos = np.stack([r * np.cos(phi), r * np.sin(phi), rng.normal(scale=0.004, size=n)], axis=1)
    stray = rng.choice(n, max(1, n // 1000), replace=False)
    pos[stray] += rng.uniform(-1.0, 1.0, (stray.size, 3))
    return pos, np.full(n, 0.005)


def snapshot(path):
    import h5py

    with h5py.File(path, "r") as f:
        return (np.ascontiguousarray(f["PartType0/Coordinates"][:], dtype=np.float64),
                np.ascontiguousarray(f["PartType0/SmoothingLength"][:], dtype=np.float64))


def build_times(pos, h, repeats):
    """Best build time (s) with the sparse grid and with the dense fallback, and whether the lists agree."""
    import lmcb.engine.neighbours as nb

    n = pos.shape[0]
    lists, best = {}, {}
    for mode in ("sparse", "dense"):
        nb.grid.SPARSE_MAX_CELLS = 2**62 if mode == "sparse" else 0
        nl = nb.NeighbourList(3, 2.0, n, skin=0.0)
        p, q = pos.copy(), h.copy()

        def permute(order, p=p, q=q):
            p[:] = p[order]
            q[:] = q[order]

        nl.update(p, q, n, permute)  # compiles, and sorts the memory order once
        lists[mode] = (nl, p, q)
        best[mode] = np.inf
    for _ in range(repeats):
        for mode in ("sparse", "dense"):
            nb.grid.SPARSE_MAX_CELLS = 2**62 if mode == "sparse" else 0
            nl, p, q = lists[mode]
            nl._have_list = False
            t0 = time.perf_counter()
            nl.update(p, q, n, lambda order: None)
            best[mode] = min(best[mode], time.perf_counter() - t0)
    nb.grid.SPARSE_MAX_CELLS = 2**62
    (ns, ps, _), (nd, pd, _) = lists["sparse"], lists["dense"]
    same = np.array_equal(ps, pd) and np.array_equal(ns.nnb[:n], nd.nnb[:n]) and all(
        np.array_equal(ns.nbr[i, : ns.nnb[i]], nd.nbr[i, : nd.nnb[i]]) for i in range(n))
    grid = nb.plan_grid(ps, n, 3, 2.0 * h.max())
    return best["sparse"], best["dense"], same, ns.sparse_gathers > 0, grid.cell_size / (2.0 * h.max()), ns.pairs / n


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, nargs="+", default=[10_000, 100_000])
    ap.add_argument("--snapshot", type=Path)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args(argv)
    os.environ.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
    import numba

    numba.set_num_threads(args.threads)
    sets = [(f"snapshot {args.snapshot.name}", *snapshot(args.snapshot))] if args.snapshot else \
        [(f"ring N = {n}", *ring(n)) for n in args.n]
    print(f"One exact list build, {args.threads} thread(s), best of {args.repeats}:\n")
    print("| set | N | neighbours | dense cell / search radius | sparse build (ms) | dense build (ms) "
          "| sparse / dense | same list |\n|---|---|---|---|---|---|---|---|")
    for name, pos, h in sets:
        ts, td, same, used, grown, nnb = build_times(pos, h, args.repeats)
        print(f"| {name} | {pos.shape[0]} | {nnb:.1f} | {grown:.2f} | {1e3 * ts:.2f} | {1e3 * td:.2f} | {ts / td:.2f} "
              f"| {'yes' if same else 'NO'} |" + ("" if used else "  (sparse grid not chosen)"))
        if not same:
            sys.exit("the sparse and dense lists differ")


if __name__ == "__main__":
    main()
