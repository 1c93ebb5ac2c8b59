"""`lmcb run SCENE --out DIR` writes what SPEC §10 promises, and refuses bad input clearly."""
import csv
import json
import subprocess
import sys

import pytest

from lmcb.engine.snapshots import list_snapshots, read_snapshot

from conftest import ROOT, SCENES


def _lmcb(*args):
    return subprocess.run([sys.executable, "-m", "lmcb.cli", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=600)


def test_run_sod_writes_snapshots_rates_and_record(tmp_path):
    out = tmp_path / "sod"
    res = _lmcb("run", str(SCENES / "sod.yaml"), "--out", str(out), "--set", "initial_conditions.n_per_length=100")
    assert res.returncode == 0, res.stderr
    snaps = list_snapshots(out)
    assert [s.name for s in snaps] == [f"snap_{k:05d}.h5" for k in range(5)]  # t = 0, 0.05, ..., 0.2
    last = read_snapshot(snaps[-1])
    assert last["header"]["Time"] == pytest.approx(0.2)
    assert last["header"]["Dimension"] == 1
    assert last["header"]["NumPart_Total"][0] == 200
    assert "initial_conditions" in last["config_yaml"]
    rows = list(csv.DictReader((out / "rates.csv").open()))
    assert list(rows[0]) == ["time", "n_domain", "injected", "accreted", "lost"]
    assert float(rows[-1]["time"]) == pytest.approx(0.2)
    record = json.loads((out / "record.json").read_text())
    for key in ("case_id", "config", "status", "error", "t_end", "steps", "particle_steps", "wall_s",
                "code_version", "health"):
        assert key in record
    assert record["status"] == "completed" and record["error"] is None
    assert record["particle_steps"] == 200 * record["steps"]
    assert set(record["health"]) >= {"nonfinite_events", "min_density", "min_internal_energy", "energy_error",
                                     "momentum_error"}


@pytest.mark.parametrize("override, message", [
    ("physics.kernel=quartic", "physics.kernel: invalid value 'quartic'; allowed: 'cubic'"),
    ("physics.gamma=1.0", "physics.gamma"),
    ("physics.radiation=1", "unknown key(s) 'radiation'"),
    ("physics.conduction=1", "physics.conduction: 1 is not of type 'object'"),  # a section since issue 5
    ("time.t_end=-1", "time.t_end"),
    ("physics.density=summation", None),  # valid for cubic: must run
])
def test_bad_scene_values_are_refused_by_name(tmp_path, override, message):
    res = _lmcb("run", str(SCENES / "sod.yaml"), "--out", str(tmp_path / "x"),
                "--set", "initial_conditions.n_per_length=50", "--set", "time.t_end=0.01", "--set", override)
    if message is None:
        assert res.returncode == 0, res.stderr
        return
    assert res.returncode == 2
    assert message in res.stderr
    assert "Traceback" not in res.stderr
    assert not (tmp_path / "x").exists()  # refused before any output


def test_werf_summation_is_refused(tmp_path):
    res = _lmcb("run", str(SCENES / "sod.yaml"), "--out", str(tmp_path / "x"), "--set", "physics.kernel=erf",
                "--set", "physics.density=summation")
    assert res.returncode == 2
    assert "summation is not available with kernel 'erf'" in res.stderr


def test_missing_scene_file(tmp_path):
    res = _lmcb("run", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "x"))
    assert res.returncode == 2 and "does not exist" in res.stderr
