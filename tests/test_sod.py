"""Sod shock tube against the exact Riemann solution (Toro ch. 4), gamma = 1.4 and 5/3.

The L1 error of density on |x| < 0.5 at t = 0.2 must fall as the resolution rises (200,
400, 800 particles per unit length), stay finite, and keep eps > 0. The bound on the finest
error, 0.01, is about twice what the engine measures (docs/verification.md), so it catches
a regression of the scheme without tripping on round-off.
"""
import pytest

from lmcb.analysis.verification import sod_errors
from lmcb.engine.run import run_scene
from lmcb.engine.snapshots import list_snapshots

from conftest import SCENES


@pytest.mark.parametrize("gamma", [1.4, 5.0 / 3.0])
def test_sod_l1_error_falls_with_resolution(tmp_path, gamma):
    errors = []
    for n in (200, 400, 800):
        out = tmp_path / f"n{n}"
        record = run_scene(SCENES / "sod.yaml", out, overrides=[("physics.gamma", gamma),
                                                                ("initial_conditions.n_per_length", n)])
        assert record["status"] == "completed"
        err = sod_errors(list_snapshots(out)[-1])
        assert err["time"] == pytest.approx(0.2)
        assert err["finite"]
        assert err["min_eint"] > 0.0
        errors.append(err)
    l1 = [e["L1_rho"] for e in errors]
    assert l1[0] > l1[1] > l1[2], l1
    assert l1[2] < 0.01
    # Velocity and pressure converge too.
    assert errors[0]["L1_v"] > errors[2]["L1_v"]
    assert errors[0]["L1_p"] > errors[2]["L1_p"]
