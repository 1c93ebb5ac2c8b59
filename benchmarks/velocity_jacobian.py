"""Whether a run's steps resolve its stiffest velocity-dependent terms: the eigenvalues of dA/dv.

At fixed positions and energies the accelerations of the viscous runs depend on the velocities
through the viscous stress (A.14-A.17), the mixing length (D.11) and the damped EoS (B.41, p*
from div v); the step limits of SPEC §3 (C_v / vrate for viscosity, the pairs' viscous rate; C_cfl h / c* for the damped
EoS) stand in for the stiffness these terms give. This measures it: matrix-free Arnoldi
(``scipy.sparse.linalg.eigs``; the dense matrix for a few hundred particles) on the Jacobian
J = dA/dv of a run's checkpoint, each product a central difference of two evaluations of every
particle, for

- the eigenvalues of largest modulus |lambda|: for dv/dt = lambda v (lambda < 0) the engine's
  leapfrog with a predicted velocity (``lmcb.engine.integrate``) is, in state (v_n, dt a_n),
  the map [[1 - z/2, (1 - z)/2], [-z, -z]] with z = -lambda dt, whose eigenvalues stay in the
  unit circle for 0 < z < 1 only (Jury: 1 + trace + det = 2 - 2z > 0). So a mode is stable
  when z = |lambda| dt < 1, dt the step of the particles it lives on;
- the eigenvalues of largest real part: a mode that grows at fixed positions (Re lambda > 0);
  the step resolves it when Re lambda dt << 1.

Each mode is reported with the particles that carry it (those with at least 5 % of its |v|^2) and z
with dt the longest next step among them (under block steps the level the engine plans for the
next cycle, ``BlockCycle.plan_levels``) and, in brackets, with their own limits
(``Simulation.particle_dt``), which the steps round down to powers of two (half that where the
damped EoS sets the limit).
``--terms without-viscosity`` evaluates with the viscosity coefficients M at 1e-300 (the same
compiled step; what is left is the damped EoS's share, the steps planned without the viscous
limit); ``--terms viscosity`` takes the difference, the viscous stress and mixing length alone,
whose z on the viscous limit itself (abs(lambda) C_v / vrate, vrate weighted by the mode's shares)
says what C_v leaves in hand.

    python benchmarks/velocity_jacobian.py RUN_DIR [--modes 4] [--terms all|without-viscosity|viscosity]
        [--c-visc X] [--seed 0] [--json] [--publish FILE:BLOCK]

``--c-visc X`` judges the same modes against the steps a run at C_v = X would plan.

The run directory is read, not changed.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np

SHARE = 0.05  # particles carrying at least this share of a mode's |v|^2 count as its support
#: A second difference step (relative to the rms velocity; the modes are found with 1e-6): where
#: A(v) is smooth the two give one eigenvalue; where it jumps (a switch of the scheme flipping
#: between v - eps and v + eps) the quotient grows as 1/eps, and the "mode" is that jump.
COARSE_EPS = 1e-4
JUMP_ROUNDS = 8  # rounds of leaving out the particles of jumps before the modes are reported (a binary
# with artificial viscosity needed 5: each round finds as many jumps as modes are asked for)


def jacobian_operator(sim, rel_eps: float = 1e-6, frozen=None):
    """dA/dv of ``sim``'s state as a ``LinearOperator`` on the flattened (n, 3) velocities:
    central differences of the accelerations, the predicted velocity perturbed by ``rel_eps``
    of the rms velocity (the engine's derivatives read ``vpred``). ``frozen``: particle rows left out
    (their velocities not perturbed, their accelerations not read): the operator on the others."""
    from scipy.sparse.linalg import LinearOperator

    p, sc, n = sim.p, sim.scheme, sim.p.n
    v0 = p.vpred[:n].copy()
    ids = p.ids[:n].copy()
    eps = rel_eps * float(np.sqrt(np.mean(v0 ** 2)) or 1.0)
    calls = [0]
    keep = np.ones((n, 1))
    if frozen is not None and len(frozen):
        keep[np.asarray(list(frozen), dtype=np.int64)] = 0.0

    def matvec(x):
        x = (np.asarray(x, dtype=float).reshape(n, 3) * keep).ravel()
        norm = np.linalg.norm(x)
        if norm == 0.0:
            return np.zeros_like(x)
        step = eps * x.reshape(n, 3) / norm
        out = []
        for sign in (1.0, -1.0):
            p.vpred[:n] = v0 + sign * step
            sc.derivatives(p)
            out.append(p.acc[:n].copy())
        calls[0] += 1
        if not np.array_equal(p.ids[:n], ids):
            raise RuntimeError("the engine reordered the particles between evaluations")
        return ((out[0] - out[1]) / (2.0 * eps) * norm * keep).ravel()

    def restore():
        p.vpred[:n] = v0
        sc.derivatives(p)

    return LinearOperator((3 * n, 3 * n), matvec=matvec, dtype=float), calls, restore


def _smooth(value, vector, coarse) -> bool:
    """Whether the eigenvalue holds at the coarse difference step: the Rayleigh quotient v^H J v of
    the unit eigenvector within 10 % of |lambda| of it (J applied to the real and imaginary parts)."""
    v = vector / np.linalg.norm(vector)
    jv = coarse.matvec(np.real(v)) + (1j * coarse.matvec(np.imag(v)) if np.any(np.imag(v)) else 0.0)
    return bool(abs(np.vdot(v, jv) - value) <= 0.1 * abs(value))


def _support(vector, n) -> np.ndarray:
    """The particles carrying at least ``SHARE`` of a mode's |v|^2 (the largest one at least)."""
    amp = (np.abs(vector.reshape(n, 3)) ** 2).sum(axis=1)
    amp /= amp.sum()
    support = np.flatnonzero(amp >= SHARE)
    return support if support.size else np.array([int(np.argmax(amp))])


def _mode(value, vector, sim, dt, step):
    """One eigenpair as a row: where it lives and what step its particles take."""
    p, n = sim.p, sim.p.n
    amp = (np.abs(vector.reshape(n, 3)) ** 2).sum(axis=1)
    amp /= amp.sum()
    support = _support(vector, n)
    r = np.linalg.norm(p.pos[support, :2], axis=1) if sim.binary is not None else np.linalg.norm(p.pos[support], axis=1)
    return {
        "lambda_re": float(value.real), "lambda_im": float(value.imag), "modulus": float(abs(value)),
        "participation": float(1.0 / np.sum(amp ** 2)),
        "support": int(support.size), "share": float(amp[support].sum()),
        "dt_limit_max": float(dt[support].max()), "z_limit": float(abs(value) * dt[support].max()),
        "step_max": float(step[support].max()), "z": float(abs(value) * step[support].max()),
        "growth_dt": float(value.real * step[support].max()),
        "nu_median": float(np.median(p.nu[support])) if getattr(p, "nu", None) is not None else None,
        # against the mode's share-weighted vrate: a particle carrying 5 % of it with a small vrate
        # is not where it lives
        "z_viscous": (float(abs(value) * sim.physics.c_visc / np.average(p.vrate[support], weights=amp[support]))
                      if getattr(p, "vrate", None) is not None and np.all(p.vrate[support] > 0) else None),
        "div_v_median": float(np.median(p.divv[support])),
        "r_median": float(np.median(r)),
    }


def _arnoldi(op, k, which, tol, seed=0):
    """``eigs`` of ``op`` from a seeded start, with a wide Krylov space (the Jacobian's modes are
    localised on a few particles each: a narrow one can converge on a cluster and miss an isolated
    larger one); when ARPACK stops short (a cluster of equal eigenvalues, e.g. the zeros of
    particles without neighbours), the pairs that converged."""
    from scipy.sparse.linalg import ArpackNoConvergence, eigs

    start = np.random.default_rng(seed).normal(size=op.shape[0])
    try:
        return eigs(op, k=k, which=which, tol=tol, v0=start, ncv=min(op.shape[0] - 1, max(2 * k + 1, 40)),
                    maxiter=max(300, op.shape[0] // 10))
    except ArpackNoConvergence as exc:
        return exc.eigenvalues, exc.eigenvectors


TERMS = ("all", "without-viscosity", "viscosity")


def _viscosity_off(sim) -> None:
    """The viscosity coefficients M at 1e-300 in ``sim`` (the same compiled step)."""
    ph = sim.physics
    if ph.viscosity != "turbulent":
        raise SystemExit(f"the viscosity's share needs a turbulent-viscosity run (this one: {ph.viscosity})")
    ph = dataclasses.replace(ph, ns_m_shear=1e-300, ns_m_bulk=1e-300 if ph.ns_m_bulk > 0 else 0.0)
    sim.physics = sim.scheme.physics = ph


def velocity_jacobian(run_dir, modes: int = 4, terms: str = "all", tol: float = 1e-4,
                      dense_below: int = 1500, find_growing: bool = True, c_visc: float | None = None,
                      seed: int = 0) -> dict:
    """The modes of dA/dv on ``run_dir``'s checkpoint: Arnoldi, or the dense Jacobian (one product
    per column) when it has at most ``dense_below`` rows. ``terms``: ``all``; ``without-viscosity``
    (the steps then planned without the viscous limit); ``viscosity``, the difference of the two
    (the viscous stress and mixing length alone, against the run's own steps)."""
    from scipy.sparse.linalg import LinearOperator

    from lmcb.engine.run import load_checkpoint
    from step_limits import next_steps

    if terms not in TERMS:
        raise SystemExit(f"terms: {terms!r} is not one of {', '.join(TERMS)}")
    sim = load_checkpoint(Path(run_dir))
    if terms == "without-viscosity":
        _viscosity_off(sim)
    ph, n = sim.physics, sim.p.n
    sim.scheme.derivatives(sim.p)
    if c_visc is not None:
        sim.physics = sim.scheme.physics = dataclasses.replace(ph, c_visc=c_visc)
    dt = sim.particle_dt(np.arange(n))  # the limits of the state as evaluated here
    step = next_steps(sim)
    work = float(np.sum(1.0 / step))
    sim.physics = sim.scheme.physics = ph
    if terms == "viscosity":
        off = load_checkpoint(Path(run_dir))  # the same state without M: dropped after, nothing to restore
        _viscosity_off(off)
        off.scheme.derivatives(off.p)
    frozen: set = set()
    products = 0
    for _ in range(JUMP_ROUNDS):
        op, calls, restore = jacobian_operator(sim, frozen=frozen)
        if terms == "viscosity":
            op_full, op_off = op, jacobian_operator(off, frozen=frozen)[0]
            op = LinearOperator(op.shape, matvec=lambda x: op_full.matvec(x) - op_off.matvec(x), dtype=float)
        if 3 * n <= dense_below:
            values, vectors = np.linalg.eig(np.column_stack([op.matvec(e) for e in np.eye(3 * n)]))
            by_modulus, by_growth = np.argsort(-np.abs(values))[:modes], np.argsort(-values.real)[:2]
            largest = (values[by_modulus], vectors[:, by_modulus])
            growing = (values[by_growth], vectors[:, by_growth])
        else:
            largest = _arnoldi(op, modes, "LM", tol, seed)
            growing = _arnoldi(op, 2, "LR", tol, seed) if find_growing else (np.zeros(0), np.zeros((3 * n, 0)))
        products += calls[0]
        restore()
        if terms == "viscosity":
            break  # a difference of two operators: its jumps are the whole operator's
        # Modes that do not hold at a coarser difference are jumps of A(v): leave their particles
        # out and look again, so that they do not stand in for (or pollute) the stiffness.
        coarse, _, restore_coarse = jacobian_operator(sim, rel_eps=COARSE_EPS, frozen=frozen)
        jumps = set()
        for values, vectors in (largest, growing):
            for k in range(len(values)):
                if not _smooth(values[k], vectors[:, k], coarse):
                    jumps |= set(_support(vectors[:, k], n).tolist())
        restore_coarse()
        if not jumps:
            break
        frozen |= jumps
    rows = {"largest": [_mode(w, largest[1][:, k], sim, dt, step) for k, w in enumerate(largest[0])],
            "growing": [_mode(w, growing[1][:, k], sim, dt, step) for k, w in enumerate(growing[0])]}
    rows["largest"].sort(key=lambda m: -m["modulus"])
    rows["growing"].sort(key=lambda m: -m["lambda_re"])
    return {"run": str(run_dir), "case": Path(run_dir).name, "t": float(sim.t), "n": int(n),
            "c_visc": ph.c_visc if c_visc is None else c_visc, "c_cfl": ph.c_cfl, "terms": terms,
            "work": work,
            "dt_limit_min": float(dt.min()), "dt_limit_median": float(np.median(dt)),
            "jacobian_products": products, "frozen": sorted(int(i) for i in frozen),
            "smooth": terms == "viscosity" or not jumps, **rows}


def report(result: dict) -> list[str]:
    """The run, then one table row per mode."""
    lines = [f"`{result['case']}` at t = {result['t']:.4g}: N = {result['n']}, C_v = {result['c_visc']}, "
             f"C_cfl = {result['c_cfl']}; terms: {result['terms']}; own step limits "
             f"{result['dt_limit_min']:.3g} (shortest) to {result['dt_limit_median']:.3g} (median); the next cycle's "
             f"steps {result['work']:.3g} particle-steps per unit time.", "",
             "| mode | lambda | particles (share) | their longest step dt (own limit) | z = abs(lambda) dt (on "
             "the limit) | abs(lambda) C_v / vrate (share-weighted) | Re(lambda) dt | median nu | median div v | median r |",
             "|:--|--:|--:|--:|--:|--:|--:|--:|--:|--:|"]

    for kind, rows in (("stiffest", result["largest"]), ("growing", result["growing"])):
        for k, m in enumerate(rows):
            lam = f"{m['lambda_re']:.4g}" + (f" {m['lambda_im']:+.3g}i" if abs(m["lambda_im"]) > 1e-9 * m["modulus"] else "")
            nu = "" if m["nu_median"] is None else f"{m['nu_median']:.3g}"
            zv = "" if m["z_viscous"] is None else f"{m['z_viscous']:.3g}"
            lines.append(f"| {kind} {k + 1} | {lam} | {m['support']} ({m['share']:.2f}) | {m['step_max']:.3g} ({m['dt_limit_max']:.3g}) | "
                         f"{m['z']:.3f} ({m['z_limit']:.3f}) | {zv} | {m['growth_dt']:.2g} | {nu} | {m['div_v_median']:.3g} | {m['r_median']:.3g} |")
    if result["frozen"]:
        lines += ["", f"Left out: {len(result['frozen'])} particles where A(v) jumps (the eigenvalue found on them did not "
                  "hold at a 100x coarser difference step, its quotient growing as 1/eps: a switch of the scheme flipping "
                  "within the difference, not a stiffness)" + ("" if result["smooth"] else
                  f"; after {JUMP_ROUNDS} rounds some modes above still do not hold") + "."]
    return lines


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir")
    ap.add_argument("--modes", type=int, default=4, help="eigenvalues of largest modulus to find")
    ap.add_argument("--terms", choices=TERMS, default="all",
                    help="the whole dA/dv, without the viscosity (M at 1e-300), or the viscosity's share alone")
    ap.add_argument("--seed", type=int, default=0, help="of Arnoldi's start vector")
    ap.add_argument("--c-visc", type=float, help="judge the modes against the steps planned at this C_v")
    ap.add_argument("--json", action="store_true", help="also print the numbers as one JSON line")
    ap.add_argument("--publish", metavar="FILE:BLOCK",
                    help="write the table to benchmarks/results/BLOCK.md and FILE's generated block BLOCK")
    a = ap.parse_args(argv)
    try:
        r = velocity_jacobian(a.run_dir, a.modes, a.terms, c_visc=a.c_visc, seed=a.seed)
    except FileNotFoundError as exc:
        raise SystemExit(f"velocity_jacobian.py: {exc}") from None
    lines = report(r)
    print("\n".join(lines))
    if a.json:
        print(json.dumps(r))
    if a.publish:
        from publishing import publish

        publish(a.publish, lines, "velocity_jacobian.py", sys.argv[1:] if argv is None else list(argv),
                f"{r['jacobian_products']} Jacobian products on the run's checkpoint, each two evaluations of "
                "every particle (no time step taken)")


if __name__ == "__main__":
    main()
