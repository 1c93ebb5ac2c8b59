"""A run that reaches an unphysical state stops clearly; progress is reported as promised."""
import io
import json
import subprocess
import sys

import h5py

from lmcb.engine.progress import Progress

from conftest import ROOT, SCENES


def test_failing_run_names_particle_step_and_quantity_and_keeps_its_checkpoint(tmp_path):
    """Werf on random positions: close pairs blow up in the first step (a known hard case)."""
    out = tmp_path / "werf"
    res = subprocess.run([sys.executable, "-m", "lmcb.cli", "run", str(SCENES / "blob.yaml"), "--out", str(out),
                          "--set", "physics.kernel=erf", "--set", "initial_conditions.n=1500",
                          "--set", "initial_conditions.seed=4"], cwd=ROOT, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 1
    record = json.loads((out / "record.json").read_text())
    assert record["status"] == "failed"
    err = record["error"]
    assert "particle id" in err and "at step" in err and ("not positive" in err or "not finite" in err)
    assert record["health_error"]["particle_id"] is not None and record["health_error"]["step"] >= 1
    assert "Traceback" not in res.stderr
    # The last good checkpoint (t = 0, written with the first snapshot) is kept.
    with h5py.File(out / "checkpoint.h5", "r") as f:
        assert f["clock"].attrs["t"] == 0.0


class _Terminal(io.StringIO):
    def isatty(self):
        return True


class _FakeSim:
    def __init__(self, t):
        self.t, self.last_dt, self.dt_limiter, self.particle_steps = t, 1e-3, "courant", 5000

        class P:
            n = 100

        self.p = P()


def test_progress_bar_on_a_terminal_shows_time_dt_n_rate_eta():
    stream = _Terminal()
    progress = Progress(0.0, 1.0, 10.0, "case", stream=stream)
    progress.last -= 1.0  # force a refresh
    progress.update(_FakeSim(0.25))
    progress.close()
    text = stream.getvalue()
    for fragment in ("case", "t=0.25/1 ", "dt=0.001 (courant)", "N=100", "particle-steps/s", "ETA"):
        assert fragment in text, fragment
    assert "t=," not in text and ", 0.25" not in text  # tqdm's ", " + postfix glitch (issue 28)


def test_progress_logs_plain_lines_off_a_terminal(caplog):
    caplog.set_level("INFO", logger="lmcb.run")
    progress = Progress(0.0, 1.0, 0.0, "case", stream=io.StringIO())
    progress.update(_FakeSim(0.5))
    assert any("0.5/1" in r.getMessage() and "particle-steps/s" in r.getMessage() for r in caplog.records)


def test_a_resumed_run_estimates_the_time_left_from_its_own_leg(caplog):
    """Resumed at t = 0.5 of 1 and at t = 0.75 after 10 s: 0.25 to go at this leg's pace is 10 s
    (counted from t = 0 it would read 3.3 s: the bug this guards against)."""
    caplog.set_level("INFO", logger="lmcb.run")
    progress = Progress(0.0, 1.0, 0.0, "case", stream=io.StringIO(), t_leg=0.5)
    progress.start -= 10.0
    progress.update(_FakeSim(0.75))
    eta = float(caplog.records[-1].getMessage().split("ETA ")[1].split(" s")[0])
    assert 9.5 <= eta <= 10.5, eta


def test_collapsing_time_step_stops_with_a_clear_error(tmp_path):
    """The damped EoS at its paper strength (K = 2e3) on a Sod shock: the step collapses (docs/physics.md);
    the run must stop with a message, not crawl on."""
    from lmcb.engine.run import run_scene

    record = run_scene(SCENES / "sod.yaml", tmp_path, overrides=[("physics.dissipation", "eos_damping"),
                                                                 ("time.dt_min", 1e-6)])
    assert record["status"] == "failed"
    assert "time.dt_min" in record["error"] and "step" in record["error"]
    assert record["health_error"]["quantity"] == "dt"


def test_a_run_whose_energy_budget_breaks_says_so_once(tmp_path, caplog, monkeypatch):
    """Past ENERGY_BUDGET_MAX a run goes on (its particles are finite and positive) but warns once, at
    the first snapshot after the crossing, and record.json keeps when and how far; the claims then do
    not judge the case. The budget is forced here (Run._health's energy_error); the W1 constant-h binary
    with eight block levels reaches 7.9 by itself (docs/physics.md, "Open problems")."""
    import logging

    from lmcb.engine import run as run_mod
    from lmcb.engine.health import ENERGY_BUDGET_MAX

    real = run_mod.Run._health

    def broken(self, sim):
        health = real(self, sim)
        health["energy_error"] = 0.0 if sim.t < 0.05 else 2.5 * ENERGY_BUDGET_MAX
        return health

    monkeypatch.setattr(run_mod.Run, "_health", broken)
    with caplog.at_level(logging.WARNING, logger="lmcb.run"):
        record = run_mod.run_scene(SCENES / "sod.yaml", tmp_path, overrides=[
            ("time.t_end", 0.1), ("output.dt_snapshot", 0.025)])
    assert record["status"] == "completed"
    warned = [r for r in caplog.records if "energy budget" in r.getMessage()]
    assert len(warned) == 1 and "2.5 x" in warned[0].getMessage()
    exceeded = json.loads((tmp_path / "record.json").read_text())["energy_budget_exceeded"]
    assert exceeded["energy_error"] == 2.5 * ENERGY_BUDGET_MAX and 0.05 <= exceeded["t"] <= 0.075 + 1e-12
