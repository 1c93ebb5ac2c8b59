"""The analyses of ``benchmarks/`` that read a run's state: they must keep agreeing with the engine."""
import sys

import numpy as np
import pytest

from lmcb.engine.run import run_scene

from conftest import ROOT, SCENES

sys.path.insert(0, str(ROOT / "benchmarks"))

import step_limits  # noqa: E402


@pytest.fixture(scope="module")
def binary_run(tmp_path_factory):
    """An interrupted binary with block steps, the orbital limit and a constant viscosity (which
    gives dA/dv a term beside the artificial viscosity's)."""
    out = tmp_path_factory.mktemp("binary") / "run"
    over = [("injection.delta", 0.01), ("injection.h", 0.01), ("time.block_levels", 3), ("time.t_end", 3.3),
            ("time.c_orbit", 0.03125), ("output.dt_snapshot", 0.55), ("output.dt_rates", 0.55),
            ("injection.opening_measure", "full"), ("physics.viscosity.model", "constant"),
            ("physics.viscosity.nu_shear", 2e-4), ("physics.viscosity.nu_bulk", 2e-4)]
    rec = run_scene(SCENES / "lmcb.yaml", out, overrides=over, stop_after_steps=60)
    assert rec["status"] == "interrupted"
    return out


def test_step_limits_splits_the_engines_own_steps_of_a_block_step_binary(binary_run):
    """``benchmarks/step_limits.py`` on an interrupted binary with block steps and the orbital limit:
    its per-limit split reproduces ``Simulation.particle_dt`` (asserted inside), every particle is set
    by one limit, deeper hierarchies never cost more, dropping a limit never adds steps, and the
    engine's own plan of the next cycle takes at least the own steps."""
    r = step_limits.step_limits(binary_run)
    by = {row["limit"]: row["particles"] for row in r["limits"]}
    assert sum(by.values()) == r["n"] > 0 and by["orbital"] > 0
    work = [r["work"](levels) for levels in (0, 3, 6, 12)]
    assert work[0] == pytest.approx(1.0 / r["dt_shortest"], rel=1e-12)  # the mean of n equal values, to round-off
    assert all(a >= b for a, b in zip(work, work[1:]))
    for name, count in by.items():
        if count:
            assert r["work"](3, without=name) <= work[1] * (1 + 1e-12)
    assert r["planned"] >= work[1] * (1 - 1e-12)  # the engine's margin, caps and neighbour rule only add steps
    lines = step_limits.report(r, [3, 6])
    assert any(line.startswith("| orbital |") for line in lines) and "C_orb = 0.03125" in lines[0]
    assert r["evaluations_by_depth"] and np.sum(r["evaluations_by_depth"]) > 0


def test_global_step_budget_steps_a_case_each_way_and_restores_the_engine():
    """``benchmarks/global_step_budget.py`` on the smoke damped case: a budget error at every mark for
    each way of stepping, the margin never longer than the global step, a fixed step below every limit
    closer than the adaptive one, and the engine's rejection factor as it was afterwards."""
    import global_step_budget as gsb

    from lmcb.engine import blocksteps

    scene = gsb._scene("erf-const-eos_damping-refine-g1.1-inviscid", "smoke", ["time.c_cfl=0.3"])
    marks = [0.1, 0.2]
    runs = {c: gsb.run_config(scene, c, marks) for c in ("global", "global@1", "margin", "fixed=2e-5", "blocks=2")}
    assert blocksteps.STIFF_OVERLONG == 2.0
    for r in runs.values():
        assert [t for t, _ in r["budget"]] == marks and all(np.isfinite(e) for _, e in r["budget"])
    assert runs["margin"]["steps"] >= runs["global"]["steps"]
    assert abs(runs["fixed=2e-5"]["budget"][-1][1]) < abs(runs["global"]["budget"][-1][1])
    lines = gsb.report("erf-const-eos_damping-refine-g1.1-inviscid", "smoke", [], marks, list(runs.values()))
    assert sum(line.startswith("| ") for line in lines) == 1 + len(runs)  # the header and a row each


def test_leapfrog_with_predicted_velocity_is_stable_for_z_below_one():
    """The stability bound ``benchmarks/velocity_jacobian.py`` judges modes by, on the engine's own
    integrator: dv/dt = lambda v (lambda < 0) through ``kick_drift_predict`` and ``final_kick`` stays
    bounded for z = -lambda dt < 1 and grows past it (the map's eigenvalues cross the unit circle at
    z = 1, where 1 + trace + det = 2 - 2z vanishes)."""
    from lmcb.engine.integrate import final_kick, kick_drift_predict

    def amplitude(z, steps=400):
        n, dt, lam = 1, 1.0, -z
        pos, vel, acc = np.zeros((n, 3)), np.ones((n, 3)), np.zeros((n, 3))
        vpred, dv = vel.copy(), np.zeros((n, 3))
        s = np.zeros(n)
        acc[:] = lam * vel
        for _ in range(steps):
            kick_drift_predict(pos, vel, vpred, acc, s, s.copy(), s.copy(), s.copy(), s.copy(), s.copy(), n, dt,
                               False, False, np.zeros(3), np.zeros(3), False, 0.0, dv)
            acc[:] = lam * vpred  # the engine's derivatives read the predicted velocity
            final_kick(vel, acc, s, s.copy(), s.copy(), s.copy(), n, dt, False)
        return abs(vel[0, 0])

    assert amplitude(0.5) < 1e-20 and amplitude(0.98) < 1.0
    assert amplitude(1.05) > 1e6  # |mu| = 1.067 a step


def test_velocity_jacobian_finds_the_stiffest_mode_of_a_viscous_binary(binary_run, monkeypatch):
    """``benchmarks/velocity_jacobian.py`` on an interrupted viscous binary (constant nu, block steps):
    Arnoldi's eigenvalue of largest modulus is the dense Jacobian's, the engine's own steps resolve
    every mode (z < 1), the product is linear and the state is left as it was."""
    import velocity_jacobian as vj

    from lmcb.engine.run import load_checkpoint

    r = vj.velocity_jacobian(binary_run, modes=2)  # dense: every mode
    assert r["n"] > 20 and r["smooth"] and all(m["z"] < 1.0 for m in r["largest"] + r["growing"])
    raw = {}
    for dense_below in (10 ** 6, 0):  # the operator as it is, no particle left out: dense and Arnoldi
        monkeypatch.setattr(vj, "JUMP_ROUNDS", 1)
        raw[dense_below] = vj.velocity_jacobian(binary_run, modes=2, dense_below=dense_below, find_growing=False)
    assert raw[0]["largest"][0]["modulus"] == pytest.approx(raw[10 ** 6]["largest"][0]["modulus"], rel=1e-3)
    sim = load_checkpoint(binary_run)
    sim.scheme.derivatives(sim.p)
    n = sim.p.n
    before = sim.p.acc[:n].copy()
    op, calls, restore = vj.jacobian_operator(sim)
    x = np.random.default_rng(0).normal(size=3 * n)
    assert np.allclose(op.matvec(2.0 * x), 2.0 * op.matvec(x), rtol=1e-5, atol=0)  # linear in x
    restore()
    assert np.array_equal(sim.p.acc[:n], before)
    lines = vj.report(r)
    assert "C_v = 0.25" in lines[0] and sum(line.startswith("| stiffest") for line in lines) == 2
