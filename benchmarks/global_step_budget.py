"""The energy budget of one grid case under ways of stepping it: where the global step's error comes from.

Each configuration runs the case (its scene at the profile, with ``--set`` overrides) from t = 0 and
reads the signed budget error (``lmcb.engine.run.Run._budget``, the error of energy.csv) at each of
``--marks``, with its particle-steps and rejected steps:

    global          the global step, its own limit each step
    global@X        the same with the stiff term's rejection at X times the post-step limit
                    (``lmcb.engine.blocksteps.STIFF_OVERLONG``, 2 in the engine)
    margin          the global step at the block path's stiff margin: a particle the stiff term
                    sets held to half its limit (``blocksteps._stiff_margin``)
    fixed=DT        the global step at a fixed DT, no limit consulted (DT must lie below them all)
    blocks=L        block steps with L levels, as the engine runs them

No output times cut the steps (the engine's runs land on each output time; here only the marks do).

    python benchmarks/global_step_budget.py [--case ID] [--profile quick] [--marks 0.4 0.8 1.2]
        [--configs global margin fixed=2e-5 blocks=4] [--set physics.dissipation=av]
        [--publish FILE:BLOCK]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml


def _scene(case, profile, sets):
    from lmcb import experiments
    from lmcb.engine import scene as scene_mod
    from lmcb.study.grid import Grid

    scene = Grid.load(experiments.path("grid.yaml")).scene(case, profile)
    for item in sets:
        key, value = item.split("=", 1)
        *path, last = key.split(".")
        where = scene
        for part in path:
            where = where[part]
        where[last] = yaml.safe_load(value)
    return scene_mod.validate(scene)


def _next_dt(sim, mode, value):
    if mode == "fixed":
        return value
    if mode == "margin" and sim.p.n:
        p, rows = sim.p, np.arange(sim.p.n)
        limit = sim.particle_dt(rows)
        limit = np.where(sim.physics.term.stiff_rows(p, rows), 0.5 * limit, limit) if sim.physics.term.stiff else limit
        return min(float(limit.min()), sim.next_dt())
    return sim.next_dt()


def run_config(scene: dict, config: str, marks) -> dict:
    """One configuration from t = 0 to the last mark: the budget error at each mark."""
    from lmcb.engine import blocksteps
    from lmcb.engine.run import Run

    mode, _, arg = config.partition("=")
    mode, _, overlong = mode.partition("@")
    scene = {**scene, "time": {**scene["time"], "block_levels": int(arg) if mode == "blocks" else 0,
                               "t_end": float(marks[-1])}}
    saved = blocksteps.STIFF_OVERLONG
    blocksteps.STIFF_OVERLONG = float(overlong) if overlong else saved
    try:
        with tempfile.TemporaryDirectory() as out:
            run = Run(scene, Path(out) / "run")
            sim, _, _ = run._start()
            wall0, rows, left = time.perf_counter(), [], list(marks)
            while left:
                dt = min(_next_dt(sim, mode, float(arg) if mode == "fixed" else None), left[0] - sim.t)
                sim.step(dt)
                if sim.t >= left[0] - 1e-12 * max(1.0, left[0]):
                    e_now, e_in = run._budget(sim.totals())
                    rows.append((left.pop(0), (e_now - e_in) / abs(e_in)))
    finally:
        blocksteps.STIFF_OVERLONG = saved
    return {"config": config, "budget": rows, "particle_steps": sim.particle_steps, "steps": sim.step_count,
            "rejected": sim.rejected_steps, "wall_s": time.perf_counter() - wall0}


def report(case, profile, sets, marks, results) -> list[str]:
    lines = [f"{case} at {profile}" + (f", with {', '.join(sets)}" if sets else "")
             + ": the signed energy budget error (E_domain + E_out - E_in) / |E_in| at each time", "",
             "| configuration | " + " | ".join(f"t = {m:g}" for m in marks) + " | particle-steps | rejected steps |",
             "|---|" + "---|" * (len(marks) + 2)]
    for r in results:
        lines.append(f"| {r['config']} | " + " | ".join(f"{e:.3g}" for _, e in r["budget"])
                     + f" | {r['particle_steps']:.3g} | {r['rejected']} |")
    return lines


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--case", default="erf-const-eos_damping-refine-g1.1-inviscid")
    ap.add_argument("--profile", default="quick")
    ap.add_argument("--marks", type=float, nargs="+", default=[0.4, 0.8, 1.2])
    ap.add_argument("--configs", nargs="+", default=["global", "global@1", "margin", "fixed=2e-5", "fixed=3e-5",
                                                      "blocks=4"])
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--publish", metavar="FILE:BLOCK")
    a = ap.parse_args(argv)
    scene = _scene(a.case, a.profile, a.sets)
    results = []
    for config in a.configs:
        r = run_config(scene, config, a.marks)
        print(f"{config}: " + ", ".join(f"t = {t:g}: {e:.3g}" for t, e in r["budget"])
              + f" ({r['particle_steps']:.3g} particle-steps, {r['wall_s']:.0f} s)", flush=True)
        results.append(r)
    lines = report(a.case, a.profile, a.sets, a.marks, results)
    print("\n".join(lines))
    if a.publish:
        from publishing import publish

        publish(a.publish, lines, "global_step_budget.py", sys.argv[1:] if argv is None else list(argv),
                "one run each, in sequence, from t = 0")


if __name__ == "__main__":
    main()
