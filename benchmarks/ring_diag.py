"""Diagnostics of the viscous Keplerian ring against Lynden-Bell & Pringle (tests/test_ring.py).

Runs experiments/scenes/ring.yaml with overrides and prints, per snapshot, tau, L1(Sigma)/M
(the test's 40 bins on 0.3..1.9), the second moment <(R-1)^2> against the exact one, the
mean and max specific thermal energy and the wall time. Usage:

    python benchmarks/ring_diag.py [spacing ...] [--set key=value ...] [--dt 0.6667] [--tend 4.6667]

e.g. ``python benchmarks/ring_diag.py 0.02 0.01 --set initial_conditions.mass_floor=1e-6``.
"""
from __future__ import annotations

import argparse
import pathlib
import tempfile
import time

import numpy as np
import yaml
from scipy.integrate import quad

from lmcb.exact.lbp import surface_density
from lmcb.engine.run import run_scene
from lmcb.engine.snapshots import list_snapshots, read_snapshot

SCENE = pathlib.Path(__file__).resolve().parents[1] / "experiments" / "scenes" / "ring.yaml"
EDGES = np.linspace(0.3, 1.9, 41)
CENTRES = 0.5 * (EDGES[1:] + EDGES[:-1])


def exact_moment(tau):
    return quad(lambda x: 2 * np.pi * x * surface_density(x, tau) * (x - 1) ** 2, 0.05, 3.0, limit=400)[0]


def profile(path, nu, tau0, ring_mass):
    snap = read_snapshot(path)
    f = snap["fields"]
    tau = tau0 + 12 * nu * snap["header"]["Time"]
    r = np.hypot(f["Coordinates"][:, 0], f["Coordinates"][:, 1])
    m = f["Masses"]
    sigma = np.histogram(r, EDGES, weights=m)[0] / (2 * np.pi * CENTRES * np.diff(EDGES))
    exact = ring_mass * surface_density(CENTRES, tau)
    l1 = float(np.sum(np.abs(sigma - exact)) / np.sum(exact))
    var = float(np.sum(m * (r - 1) ** 2) / m.sum())
    # Each particle's mass spread over [R - w/2, R + w/2], w = sqrt(m/rho) its own size: no aliasing of
    # rings of particles against the bins.
    l1_dep = float(np.sum(np.abs(deposit(r, m, np.sqrt(m / f["Density"])) - exact)) / np.sum(exact))
    # The SPH estimate: in 2D the summation density is Sigma; L1 = sum_i (m_i/rho_i) |rho_i - Sigma(R_i)| / M.
    rho = f["Density"]
    l1_sph = float(np.sum(m / rho * np.abs(rho - ring_mass * surface_density(r, tau))) / m.sum())
    e = f["InternalEnergy"]
    return tau, l1, l1_dep, l1_sph, var, exact_moment(tau), float(np.average(e, weights=m)), float(e.max())


def deposit(r, m, w):
    """Sigma in the bins EDGES from top-hat radial deposits of width w (mass conserved inside the range)."""
    lo, hi = r - 0.5 * w, r + 0.5 * w
    frac = np.clip(np.minimum(hi[:, None], EDGES[None, 1:]) - np.maximum(lo[:, None], EDGES[None, :-1]), 0, None) / w[:, None]
    return (m[:, None] * frac).sum(0) / (2 * np.pi * CENTRES * np.diff(EDGES))


def parse_value(s):
    try:
        return float(s) if s.lower() not in ("true", "false") and "." in s or "e" in s.lower() else yaml.safe_load(s)
    except ValueError:
        return yaml.safe_load(s)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("spacings", nargs="*", type=float, default=[0.02])
    ap.add_argument("--set", action="append", default=[], help="key=value override (dotted)")
    ap.add_argument("--dt", type=float, default=None, help="snapshot interval")
    ap.add_argument("--tend", type=float, default=None)
    args = ap.parse_args()
    scene = yaml.safe_load(SCENE.read_text())
    ic = scene["initial_conditions"]
    for spacing in args.spacings:
        ov = [("initial_conditions.spacing", spacing)]
        ov += [(k, parse_value(v)) for k, v in (s.split("=", 1) for s in args.set)]
        if args.dt:
            ov += [("output.dt_snapshot", args.dt), ("output.dt_rates", args.dt)]
        if args.tend:
            ov += [("time.t_end", args.tend)]
        nu = dict(ov).get("initial_conditions.nu", ic["nu"])
        tau0 = dict(ov).get("initial_conditions.tau0", ic["tau0"])
        mring = dict(ov).get("initial_conditions.ring_mass", 1e-3)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            rec = run_scene(SCENE, tmp, overrides=ov)
            wall = time.perf_counter() - t0
            snaps = list_snapshots(tmp)
            n = read_snapshot(snaps[0])["fields"]["Masses"].size
            print(f"# spacing {spacing}  N = {n}  {rec['status']}  wall {wall:.1f} s  steps {rec.get('steps', '?')}  "
                  f"overrides {args.set}")
            print("#   tau   L1(hist) L1(dep) L1(sph)  var/var_exact   <eps>      max eps")
            for p in snaps:
                tau, l1, l1d, l1s, var, vex, em, emax = profile(p, nu, tau0, mring)
                print(f"  {tau:7.4f}  {l1:6.3f}  {l1d:6.3f}  {l1s:6.3f}   {var / vex:7.4f}     {em:9.2e}  {emax:9.2e}")


if __name__ == "__main__":
    main()
