"""Benchmark of the engine's SPH step against the reference steps of ../shared/bench/.

One command measures, in the same run (the machine is shared and noisy, so only ratios
measured side by side mean anything):

- the C reference (``sph_ref.c``, gcc -O3 -march=native -ffast-math -fopenmp),
- the numba reference (``sph_ref_numba.py`` with SPH_FASTMATH=1),
- the engine: cubic kernel, constant h, Monaghan AV, periodic unit box, N random particles
  with h = 1.2 N^(-1/3) (about 57.9 neighbours, as the references),

on 1 and 2 threads, and prints a table of density-loop and force-loop pair interactions per
second, particle-steps per second, and the engine / reference ratios. "Pairs" are i -> j
evaluations, self excluded, as the references count them. The engine's step is its whole
step (sort, neighbour search, density, EoS, forces, time-step limits, leapfrog, health check).

    python benchmarks/bench_step.py [--n 100000] [--steps 10] [--threads 1 2] [--out benchmarks/out]
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
SHARED_BENCH = ROOT.parent / "shared" / "bench"


def _parse(text: str) -> dict:
    out = {}
    for key in ("density_pairs_per_s", "force_pairs_per_s", "particle_steps_per_s", "mean_nb"):
        m = re.search(rf"{key}=([0-9.eE+-]+)", text)
        if m:
            out[key] = float(m.group(1))
    return out


def run_c_reference(n: int, steps: int, threads: int, build_dir: Path) -> dict | None:
    src = SHARED_BENCH / "sph_ref.c"
    if not src.exists() or shutil.which("gcc") is None:
        return None
    exe = build_dir / "sph_ref"
    if not exe.exists() or exe.stat().st_mtime < src.stat().st_mtime:
        subprocess.run(["gcc", "-O3", "-march=native", "-ffast-math", "-fopenmp", str(src), "-o", str(exe), "-lm"],
                       check=True)
    env = dict(os.environ, OMP_NUM_THREADS=str(threads))
    res = subprocess.run([str(exe), str(n), str(steps)], capture_output=True, text=True, env=env, check=True)
    return _parse(res.stdout)


def run_numba_reference(n: int, steps: int, threads: int) -> dict | None:
    src = SHARED_BENCH / "sph_ref_numba.py"
    if not src.exists():
        return None
    env = dict(os.environ, SPH_FASTMATH="1")
    res = subprocess.run([sys.executable, str(src), "--n", str(n), "--steps", str(steps), "--threads", str(threads)],
                         capture_output=True, text=True, env=env, check=True)
    return _parse(res.stdout)


def run_engine(n: int, steps: int, threads: int) -> dict:
    """Time the engine in a subprocess (numba's thread count is fixed per process)."""
    code = f"import sys; sys.path.insert(0, {str(ROOT / 'benchmarks')!r}); import bench_step; bench_step._engine_inner({n}, {steps}, {threads})"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=ROOT)
    return json.loads(res.stdout.strip().splitlines()[-1])


def _engine_inner(n: int, steps: int, threads: int) -> None:
    import numba

    numba.set_num_threads(threads)
    from engine.particles import Particles
    from engine.scheme import Physics
    from engine.simulation import Simulation

    rng = np.random.default_rng(1)
    pos = rng.random((n, 3))
    vel = 0.1 * (rng.random((n, 3)) - 0.5)
    h = 1.2 / n ** (1 / 3)
    p = Particles(n)
    p.add(pos, vel, 1.0 / n, h, 1.0, 1.0)
    physics = Physics(dim=3, kernel="cubic", periodic=True, box_lo=(0, 0, 0), box_hi=(1, 1, 1), gamma=5 / 3)
    t0 = time.perf_counter()
    sim = Simulation(physics, p)
    sim.step(1e-4 * h)  # warm-up: first-call dispatch
    compile_s = time.perf_counter() - t0
    dt = 1e-4 * h
    step_times = []
    for _ in range(steps):
        t = time.perf_counter()
        sim.step(dt)
        step_times.append(time.perf_counter() - t)
    sc = sim.scheme
    nl = sc.neighbours
    dens, force = [], []
    for _ in range(steps):
        t = time.perf_counter()
        sc.density(p)
        t1 = time.perf_counter()
        sc.forces(p)
        t2 = time.perf_counter()
        dens.append(t1 - t)
        force.append(t2 - t1)
    pairs = nl.pairs
    print(json.dumps({
        "density_pairs_per_s": pairs / float(np.median(dens)),
        "force_pairs_per_s": pairs / float(np.median(force)),
        "particle_steps_per_s": n / float(np.median(step_times)),
        "mean_nb": pairs / n,
        "compile_s": compile_s,
    }))


def _fmt(x):
    return "—" if x is None else f"{x:.3g}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "out"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for threads in args.threads:
        for name, fn in (("C -O3 -ffast-math", lambda: run_c_reference(args.n, args.steps, threads, out)),
                         ("numba reference + fastmath", lambda: run_numba_reference(args.n, args.steps, threads)),
                         ("lmcb engine", lambda: run_engine(args.n, args.steps, threads))):
            print(f"running {name} on {threads} thread(s) ...", flush=True)
            r = fn()
            rows.append({"impl": name, "threads": threads, **(r or {})})
    lines = [f"N = {args.n}, {args.steps} steps (medians), cubic kernel, constant h, AV, periodic box", "",
             "| implementation | threads | mean nb | density pairs/s | force pairs/s | particle-steps/s | engine / this (step) |",
             "|---|---|---|---|---|---|---|"]
    for r in rows:
        eng = next(e for e in rows if e["impl"] == "lmcb engine" and e["threads"] == r["threads"])
        ratio = (eng.get("particle_steps_per_s", 0) / r["particle_steps_per_s"]) if r.get("particle_steps_per_s") else None
        lines.append(f"| {r['impl']} | {r['threads']} | {_fmt(r.get('mean_nb'))} | {_fmt(r.get('density_pairs_per_s'))} | "
                     f"{_fmt(r.get('force_pairs_per_s'))} | {_fmt(r.get('particle_steps_per_s'))} | {_fmt(ratio)} |")
    table = "\n".join(lines)
    print(table)
    (out / "bench_step.md").write_text(table + "\n")
    (out / "bench_step.json").write_text(json.dumps(rows, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
