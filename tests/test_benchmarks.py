"""The analyses of ``benchmarks/`` that read a run's state: they must keep agreeing with the engine."""
import sys

import numpy as np

from lmcb.engine.run import run_scene

from conftest import ROOT, SCENES

sys.path.insert(0, str(ROOT / "benchmarks"))

import step_limits  # noqa: E402


def test_step_limits_splits_the_engines_own_steps_of_a_block_step_binary(tmp_path):
    """``benchmarks/step_limits.py`` on an interrupted binary with block steps and the orbital limit:
    its per-limit split reproduces ``Simulation.particle_dt`` (asserted inside), every particle is set
    by one limit, deeper hierarchies never cost more, and dropping a limit never adds steps."""
    over = [("injection.delta", 0.01), ("injection.h", 0.01), ("time.block_levels", 3), ("time.t_end", 3.3),
            ("time.c_orbit", 0.03125), ("output.dt_snapshot", 0.55), ("output.dt_rates", 0.55),
            ("injection.opening_measure", "full")]
    rec = run_scene(SCENES / "lmcb.yaml", tmp_path / "run", overrides=over, stop_after_steps=60)
    assert rec["status"] == "interrupted"
    r = step_limits.step_limits(tmp_path / "run")
    by = {row["limit"]: row["particles"] for row in r["limits"]}
    assert sum(by.values()) == r["n"] > 0 and by["orbital"] > 0 and by["viscous"] == 0
    work = [r["work"](levels) for levels in (0, 3, 6, 12)]
    assert work[0] == 1.0 / r["dt_shortest"] and all(a >= b for a, b in zip(work, work[1:]))
    for name, count in by.items():
        if count:
            assert r["work"](3, without=name) <= work[1] * (1 + 1e-12)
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
