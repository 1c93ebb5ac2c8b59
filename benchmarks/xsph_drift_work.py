"""The external potential's work on the XSPH drift correction, against a run's energy budget.

XSPH (A.18) drifts particles with v + eps_x dv while the kick changes v^2/2 by -grad(Phi).v dt, so
the total energy Sum m (v^2/2 + eps + Phi) changes at the unbalanced rate Sum m grad(Phi).eps_x dv
(docs/physics.md, ``xsph``). This evaluates that rate on a run's latest checkpoint and sets it beside
the run's mean budget rate (record.json: energy_error x |injected energy| / t):

    python benchmarks/xsph_drift_work.py RUN_DIR      # e.g. a run of erf-const-av-xsph-g1.1-inviscid

The run directory is read, not changed.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np


def _potential_gradient(pos, n, binary):
    """grad(Phi) of the Roche potential: minus the engine's gravity and centrifugal acceleration
    (the Coriolis acceleration does no work)."""
    from lmcb.engine.physics.external import roche_acceleration

    acc = np.zeros((n, 3))
    roche_acceleration(pos, np.arange(n), binary.m1, binary.m2, binary.separation, binary.omega, acc)
    return -acc


def drift_work(run_dir) -> dict:
    from lmcb.engine.run import load_checkpoint

    run_dir = Path(run_dir)
    sim = load_checkpoint(run_dir)
    if not sim.physics.xsph:
        raise SystemExit(f"{run_dir}: physics.xsph is off in its scene")
    p = sim.p
    p.vpred[:p.n], p.epred[:p.n], p.rhopred[:p.n] = p.vel[:p.n], p.eint[:p.n], p.rho[:p.n]
    sim.scheme.derivatives(p)  # fills xsph_dv for the state as it is
    n = p.n
    per_particle = p.mass[:n] * np.einsum("ij,ij->i", _potential_gradient(p.pos, n, sim.binary),
                                          sim.physics.xsph_eps * p.xsph_dv[:n])
    rate = float(per_particle.sum())
    top = per_particle[np.argsort(-np.abs(per_particle))[: max(n // 100, 1)]]  # the largest 1 %, signed
    record = json.loads((run_dir / "record.json").read_text())
    injected = abs(record["accounting"]["injected"]["energy"])
    return {"t": sim.t, "n": n, "drift_work_rate": rate, "top_1pc_share": float(top.sum() / rate),
            "budget": record["health"]["energy_error"],
            "mean_budget_rate": record["health"]["energy_error"] * injected / sim.t}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run_dir")
    try:
        r = drift_work(ap.parse_args(argv).run_dir)
    except FileNotFoundError as exc:
        raise SystemExit(f"xsph_drift_work.py: {exc}") from None
    print(f"t = {r['t']:.4g}, N = {r['n']}: Sum m grad(Phi).eps dv = {r['drift_work_rate']:.3g} per unit time "
          f"({r['top_1pc_share']:.0%} from 1 % of the particles); budget {r['budget']:.3g}, its mean rate "
          f"{r['mean_budget_rate']:.3g} per unit time")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
