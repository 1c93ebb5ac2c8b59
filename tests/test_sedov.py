"""Sedov-Taylor blast (3D) against the similarity solution (lmcb.exact.sedov).

At t = 0.04 (shock at ~0.32 of a unit box, 32^3 particles, h = 1.2 dx) the half-height
shock radius must match R = xi0 (E t^2 / rho)^(1/5) within 5 % (the issue's bound; the
engine measures +3.4 %), and the total energy E = 1 must hold within 1 %.
"""
import pytest

from lmcb.analysis.verification import sedov_shock
from lmcb.engine.run import run_scene
from lmcb.engine.snapshots import list_snapshots

from conftest import SCENES


def test_sedov_shock_radius_and_energy(tmp_path):
    record = run_scene(SCENES / "sedov.yaml", tmp_path)
    assert record["status"] == "completed"
    shock = sedov_shock(list_snapshots(tmp_path)[-1])
    assert shock["time"] == pytest.approx(0.04)
    assert shock["r_shock"] == pytest.approx(shock["r_exact"], rel=0.05)
    assert shock["energy"] == pytest.approx(1.0, rel=0.01)
    assert record["health"]["min_internal_energy"] > 0.0
    assert record["health"]["energy_error"] < 0.01
