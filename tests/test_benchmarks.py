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
