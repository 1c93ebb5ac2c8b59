"""p*/p - 1 of the damped EoS (B.41-B.42) on a mature disc, under each reading of its density n.

    python benchmarks/eos_damping_readings.py RUN_DIR/snapshots/snap_00020.h5 [--out benchmarks/results]

Takes a snapshot of a binary run (any dissipation), evaluates the derivatives once with the damped
EoS switched on (the same particles, the run's kernel and refinements), and prints the percentiles of
p*/p - 1 over the compressing particles (div v < 0) for: the SPH particle number density with the
paper's K = 2e3 (SPEC §4), the gas's molecular number density with K = 2e3, and the particle density
with K = 1e-5 (the K the paper's 'p*/p - 1 ~ 1e-6 - 1e-5' implies with it). Writes
eos_damping_readings.{csv,md} (with date, commit and host) to --out.
"""
from __future__ import annotations

import argparse
import datetime
import socket
from pathlib import Path

import h5py
import numpy as np
import pandas as pd
import yaml

from lmcb.engine import scene as scene_mod
from lmcb.engine.particles import Particles
from lmcb.engine.physics.eos_damping import damped_pressure
from lmcb.engine.provenance import code_version
from lmcb.engine.run import physics_from_scene, units_of_scene
from lmcb.engine.scheme import Scheme

READINGS = (("particles", 2.0e3), ("molecules", 2.0e3), ("particles", 1.0e-5))


def evaluate(snapshot: Path) -> tuple[dict, pd.DataFrame]:
    with h5py.File(snapshot) as f:
        g = f["PartType0"]
        scene = yaml.safe_load(f["Config"].attrs["yaml"])
        t = float(f["Header"].attrs["Time"])
        arrays = {k: g[k][:] for k in ("Coordinates", "Velocities", "Masses", "Density", "InternalEnergy",
                                       "SmoothingLength")}
    scene["physics"]["dissipation"] = "eos_damping"
    scene["time"]["block_levels"] = 0
    scene = scene_mod.validate(scene)
    physics = physics_from_scene(scene)
    n = len(arrays["Masses"])
    p = Particles(n, effects=physics.effects())
    p.add(arrays["Coordinates"], arrays["Velocities"], arrays["Masses"], arrays["SmoothingLength"],
          arrays["Density"], arrays["InternalEnergy"])
    p.vpred[:n], p.epred[:n] = p.vel[:n], p.eint[:n]
    if "rhopred" in p.effects or hasattr(p, "rhopred"):
        p.rhopred[:n] = p.rho[:n]
    Scheme(physics, capacity=n).derivatives(p)
    compressing = p.divv[:n] < 0
    ex, cstar = np.empty(n), np.empty(n)
    rows = []
    for density, k in READINGS:
        count_mass = 0.0 if density == "particles" else units_of_scene(scene).molecule_mass(scene["physics"]["mu"])
        damped_pressure(p.rho, p.mass, p.pres, p.cs, p.divv, n, scene["dimension"], k, physics.eos_r, count_mass,
                        ex, cstar)
        excess = ex[:n][compressing] * p.rho[:n][compressing] ** 2 / p.pres[:n][compressing]
        q10, q50, q90 = np.percentile(excess, [10, 50, 90])
        rows.append({"number_density": density, "K": k, "p10": q10, "median": q50, "p90": q90,
                     "signal_speed_ratio_median": float(np.median(cstar[:n][compressing] / p.cs[:n][compressing]))})
    meta = {"snapshot": str(snapshot), "case": scene["name"], "time": t, "particles": n,
            "compressing": int(compressing.sum()), "date": datetime.date.today().isoformat(),
            "commit": code_version(), "host": socket.gethostname()}
    return meta, pd.DataFrame(rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("snapshot", type=Path)
    ap.add_argument("--out", type=Path, default=Path(__file__).parent / "results")
    args = ap.parse_args(argv)
    meta, df = evaluate(args.snapshot)
    args.out.mkdir(parents=True, exist_ok=True)
    df.to_csv(args.out / "eos_damping_readings.csv", index=False)
    head = ", ".join(f"{k} {v}" for k, v in meta.items())
    (args.out / "eos_damping_readings.md").write_text(
        f"# p*/p - 1 of B.41 under each reading of n\n\n{head}\n\n" + df.to_markdown(index=False, floatfmt=".3g") + "\n")
    print(head)
    print(df.to_string(index=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
