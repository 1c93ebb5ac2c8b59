"""Benchmark of the engine's SPH step against the reference steps of ../shared/bench/.

One command measures, in the same run (the machine is shared and noisy, so only ratios
measured side by side mean anything), in interleaved rounds (C, numba, engine, C, ...):

- the C reference (``sph_ref.c``, gcc -O3 -march=native -ffast-math -fopenmp),
- the numba reference (``sph_ref_numba.py`` with SPH_FASTMATH=1),
- the engine: cubic kernel, constant h, Monaghan AV, periodic unit box, N random particles
  with h = 1.2 N^(-1/3) (about 57.9 neighbours, as the references), stepped as a run steps it:
  leapfrog steps of the Courant length, the neighbour list kept across steps (Verlet skin,
  ``lmcb.engine.neighbours``), timed after ``--warmup`` steps (random positions relax violently
  first; the displacements per step double and decay within ~40 steps). The same engine with skin 0 (a fresh search every step) runs in the
  same process, interleaved step block by step block, so the gain from reuse is a ratio
  measured side by side; both runs are bit-identical, so they do the same work,

on 1 and 2 threads, and prints a table of density-loop and force-loop pair interactions per
second, particle-steps per second, and the engine / reference ratios, plain and pair-weighted
(particle-steps/s times neighbours per particle: equal work per pair). "Pairs" are i -> j
evaluations, self excluded, as the references count them. The engine's step is its whole
step (neighbour list, density, EoS, forces, time-step limits, leapfrog, health check); its
particle-steps/s is the mean over a block of steps (the list is rebuilt on some steps only),
the median over rounds. The references rebuild their list every step, as they are written.

    python benchmarks/bench_step.py [--n 100000] [--steps 10] [--rounds 3] [--warmup 40] [--threads 1 2]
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
ENGINE = "lmcb engine"
ENGINE_SKIN0 = "lmcb engine, skin 0"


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


class EngineWorker:
    """An engine process (numba's thread count is fixed per process) that keeps its two runs
    between rounds, as a simulation keeps its neighbour list from step to step."""

    def __init__(self, n: int, threads: int, warmup: int):
        code = (f"import sys; sys.path.insert(0, {str(ROOT / 'benchmarks')!r}); import bench_step; "
                f"bench_step._engine_worker({n}, {threads}, {warmup})")
        self.proc = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     text=True, cwd=ROOT)
        self._read()  # set-up done

    def _read(self) -> dict:
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"engine worker exited with {self.proc.wait()}")
        return json.loads(line)

    def measure(self, steps: int) -> dict:
        self.proc.stdin.write(f"{steps}\n")
        self.proc.stdin.flush()
        return self._read()

    def close(self) -> None:
        self.proc.stdin.close()
        self.proc.wait()


def _engine_worker(n: int, threads: int, warmup: int) -> None:
    """Answer each line ``steps`` on stdin with a JSON line: both runs, ``steps`` steps each."""
    import numba

    numba.set_num_threads(threads)
    from bench_skin import relaxed_simulations

    from lmcb.engine.neighbours import DEFAULT_SKIN

    relaxed = relaxed_simulations(n, (DEFAULT_SKIN, 0.0), warmup)
    sims = {ENGINE: relaxed[DEFAULT_SKIN], ENGINE_SKIN0: relaxed[0.0]}
    for sim in sims.values():
        sim.step()  # first-call dispatch
    print(json.dumps({"ready": True}), flush=True)
    for line in sys.stdin:
        steps = int(line)
        out = {}
        for name, sim in sims.items():
            nl = sim.scheme.neighbours
            builds, evaluations = nl.rebuilds, nl.evaluations
            t = time.perf_counter()
            for _ in range(steps):
                sim.step()
            step_s = (time.perf_counter() - t) / steps
            out[name] = {"particle_steps_per_s": n / step_s, "mean_nb": nl.pairs / n,
                         "evaluations_per_search": (nl.evaluations - evaluations) / max(nl.rebuilds - builds, 1)}
        # Pair rates of the loops alone, on the list of the current step (skin run: the exact list).
        sc, p = sims[ENGINE].scheme, sims[ENGINE].p
        t = time.perf_counter()
        sc.density(p)
        t1 = time.perf_counter()
        sc.forces(p)
        t2 = time.perf_counter()
        pairs = sc.neighbours.pairs
        out[ENGINE].update(density_pairs_per_s=pairs / (t1 - t), force_pairs_per_s=pairs / (t2 - t1))
        same = np.array_equal(sims[ENGINE].p.pos[:n], sims[ENGINE_SKIN0].p.pos[:n])
        out["bit_identical"] = bool(same)
        print(json.dumps(out), flush=True)


def _fmt(x):
    return "—" if x is None else f"{x:.3g}"


def _median(rows: list, key: str):
    values = [r[key] for r in rows if r and r.get(key) is not None]
    return float(np.median(values)) if values else None


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--warmup", type=int, default=40, help="engine steps before timing (the random start relaxes)")
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "out"))
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    keys = ("density_pairs_per_s", "force_pairs_per_s", "particle_steps_per_s", "mean_nb", "evaluations_per_search")
    rows = []
    identical = True
    for threads in args.threads:
        print(f"{threads} thread(s): engine set-up ...", flush=True)
        worker = EngineWorker(args.n, threads, args.warmup)
        samples = {name: [] for name in ("C -O3 -ffast-math", "numba reference + fastmath", ENGINE, ENGINE_SKIN0)}
        try:
            for r in range(args.rounds):
                print(f"  round {r + 1}/{args.rounds}: C, numba reference, engine", flush=True)
                samples["C -O3 -ffast-math"].append(run_c_reference(args.n, args.steps, threads, out))
                samples["numba reference + fastmath"].append(run_numba_reference(args.n, args.steps, threads))
                res = worker.measure(args.steps)
                identical &= res.pop("bit_identical")
                for name, values in res.items():
                    samples[name].append(values)
        finally:
            worker.close()
        for name, values in samples.items():
            rows.append({"impl": name, "threads": threads, **{k: _median(values, k) for k in keys}})
    lines = [f"N = {args.n}; medians of {args.rounds} interleaved rounds of {args.steps} steps; cubic kernel, constant "
             f"h, AV, periodic box. Engine: Courant leapfrog steps after {args.warmup} steps of relaxation, list kept "
             f"across steps (skin {_skin()} h); skin-0 run bit-identical to it: {identical}.", "",
             "| implementation | threads | mean nb | density pairs/s | force pairs/s | particle-steps/s | "
             "steps per search | engine / this (step) | engine / this (pair-weighted) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        eng = next(e for e in rows if e["impl"] == ENGINE and e["threads"] == r["threads"])
        ratio = weighted = None
        if r.get("particle_steps_per_s") and eng.get("particle_steps_per_s"):
            ratio = eng["particle_steps_per_s"] / r["particle_steps_per_s"]
            if r.get("mean_nb") and eng.get("mean_nb"):
                weighted = ratio * eng["mean_nb"] / r["mean_nb"]
        lines.append(f"| {r['impl']} | {r['threads']} | {_fmt(r.get('mean_nb'))} | {_fmt(r.get('density_pairs_per_s'))} "
                     f"| {_fmt(r.get('force_pairs_per_s'))} | {_fmt(r.get('particle_steps_per_s'))} | "
                     f"{_fmt(r.get('evaluations_per_search')) if r['impl'].startswith(ENGINE) else '1'} | "
                     f"{_fmt(ratio)} | {_fmt(weighted)} |")
    table = "\n".join(lines)
    print(table)
    (out / "bench_step.md").write_text(table + "\n")
    (out / "bench_step.json").write_text(json.dumps(rows, indent=2) + "\n")
    return 0


def _skin():
    from lmcb.engine.neighbours import DEFAULT_SKIN

    return f"{DEFAULT_SKIN:g}"


if __name__ == "__main__":
    sys.exit(main())
