"""Checkpoint and restart (SPEC §8, §10): an interrupted run resumes to the same state, bit for bit."""
import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from lmcb.engine import checkpoint
from lmcb.engine.run import run_scene
from lmcb.engine.rundir import LOCK
from lmcb.engine.snapshots import list_snapshots, read_snapshot

from conftest import ROOT, SCENES

SEDOV_SMALL = [("initial_conditions.n_side", 16), ("time.t_end", 0.02), ("output.dt_snapshot", 0.005),
               ("output.dt_rates", 0.0025)]


def _assert_same_snapshots(a, b):
    sa, sb = list_snapshots(a), list_snapshots(b)
    assert [p.name for p in sa] == [p.name for p in sb] and sa
    for pa, pb in zip(sa, sb):
        fa, fb = read_snapshot(pa), read_snapshot(pb)
        assert fa["header"]["Time"] == fb["header"]["Time"]
        assert fa["header"]["Step"] == fb["header"]["Step"]
        for name, arr in fa["fields"].items():
            assert np.array_equal(arr, fb["fields"][name]), f"{pa.name}:{name} differs"
    assert (a / "rates.csv").read_text() == (b / "rates.csv").read_text()


def test_stop_and_resume_is_bit_identical(tmp_path):
    whole = run_scene(SCENES / "sedov.yaml", tmp_path / "whole", overrides=SEDOV_SMALL)
    assert whole["status"] == "completed"
    # Stop mid-interval (not at a snapshot), twice, resuming each time.
    first = run_scene(SCENES / "sedov.yaml", tmp_path / "split", overrides=SEDOV_SMALL, stop_after_steps=7)
    assert first["status"] == "interrupted" and "--resume" in first["error"]
    second = run_scene(SCENES / "sedov.yaml", tmp_path / "split", overrides=SEDOV_SMALL, resume=True,
                       stop_after_steps=11)
    assert second["status"] == "interrupted" and second["resumed_from"] == "checkpoint.h5"
    third = run_scene(SCENES / "sedov.yaml", tmp_path / "split", overrides=SEDOV_SMALL, resume=True)
    assert third["status"] == "completed"
    assert third["steps"] == whole["steps"]
    _assert_same_snapshots(tmp_path / "whole", tmp_path / "split")
    # The record's timings are the whole run's (every leg), this leg's are leg_*; both cover the same steps.
    assert third["timed_from"] == whole["timed_from"] == {"t": 0.0, "step": 0, "particle_steps": 0}
    legs = first["leg_wall_s"] + second["leg_wall_s"] + third["leg_wall_s"]
    assert third["wall_s"] == pytest.approx(legs, abs=0.5)  # each leg's checkpoint is written as it stops
    assert third["compile_s"] > third["leg_compile_s"] and third["cpu_s"] > 0



# The smoke binary (test_skin) with block steps, to t = 3.3: the stream reaches R_in at t ~ 2.7,
# so particles are injected before the stop and injected and removed after the resume.
# SPEC's narrower stream: a fifth of the binary scene's particles, the same injection and removal
BINARY_BLOCKS = [("injection.delta", 0.01), ("injection.h", 0.01), ("time.block_levels", 3), ("time.t_end", 3.3),
                 ("output.dt_snapshot", 0.55), ("output.dt_rates", 0.55), ("injection.opening_measure", "full")]


def test_block_step_binary_resumes_bit_identically(tmp_path):
    """Block steps keep the last evaluation's list through injection and removal for the next
    cycle's limiter (``NeighbourList.add``, ``remove``); a resumed run has no list and builds one,
    without reordering the particles (``update(reorder=False)``), and goes on as the uninterrupted
    run does, bit for bit. (Here the injected particles, at the largest x, sit where the sort would
    put them, so a resume that did sort would pass too: the rule is argued in ``update``.)"""
    whole = run_scene(SCENES / "lmcb.yaml", tmp_path / "whole", overrides=BINARY_BLOCKS)
    assert whole["status"] == "completed"
    first = run_scene(SCENES / "lmcb.yaml", tmp_path / "split", overrides=BINARY_BLOCKS,
                      stop_after_steps=whole["steps"] * 3 // 4)
    assert first["status"] == "interrupted"
    second = run_scene(SCENES / "lmcb.yaml", tmp_path / "split", overrides=BINARY_BLOCKS, resume=True)
    assert second["status"] == "completed" and second["steps"] == whole["steps"]
    assert second["particle_steps"] == whole["particle_steps"]
    _assert_same_snapshots(tmp_path / "whole", tmp_path / "split")
    assert (tmp_path / "split" / "energy.csv").read_text() == (tmp_path / "whole" / "energy.csv").read_text()
    removed = {k: whole["accounting"][k]["count"] - first["accounting"][k]["count"] for k in ("accreted", "lost")}
    assert first["accounting"]["injected"]["count"] > 0 and sum(removed.values()) > 0, removed

def test_damped_eos_block_step_binary_resumes_bit_identically(tmp_path):
    """A stiff term's block cycles carry state between cycles (the caps of the particles whose steps
    proved over-long, ``Simulation._advance_blocks``): the checkpoint keeps them, so a resumed run
    rejects and caps as the uninterrupted one, bit for bit."""
    over = [("injection.delta", 0.01), ("injection.h", 0.01), ("time.block_levels", 3), ("time.t_end", 1.5),
            ("output.dt_snapshot", 0.5), ("output.dt_rates", 0.5), ("injection.opening_measure", "full"),
            ("physics.dissipation", "eos_damping"), ("physics.kernel", "cubic")]
    whole = run_scene(SCENES / "lmcb.yaml", tmp_path / "whole", overrides=over)
    assert whole["status"] == "completed" and whole["health"]["rejected_steps"] > 0
    first = run_scene(SCENES / "lmcb.yaml", tmp_path / "split", overrides=over, stop_after_steps=whole["steps"] * 3 // 4)
    assert first["status"] == "interrupted"
    second = run_scene(SCENES / "lmcb.yaml", tmp_path / "split", overrides=over, resume=True)
    assert second["status"] == "completed" and second["steps"] == whole["steps"]
    assert second["particle_steps"] == whole["particle_steps"]
    assert second["health"]["rejected_steps"] == whole["health"]["rejected_steps"]
    assert second["block_steps"] == whole["block_steps"]
    _assert_same_snapshots(tmp_path / "whole", tmp_path / "split")


def test_loop_cost_counts_the_particle_steps_the_timings_cover():
    from lmcb.analysis.db import loop_cost

    fresh = {"wall_s": 10.0, "compile_s": 2.0, "particle_steps": 800, "resumed_from": None,
             "timed_from": {"t": 0.0, "step": 0, "particle_steps": 0}}
    assert loop_cost(fresh) == (8.0, 800)
    # resumed from a checkpoint that carried no timings: timed from the resume point
    late = {**fresh, "resumed_from": "checkpoint.h5", "timed_from": {"t": 5.0, "step": 50, "particle_steps": 300}}
    assert loop_cost(late) == (8.0, 500)
    assert loop_cost({"record": late, **late}) == (8.0, 500)  # a database row: its record decoded beside it
    old = {k: v for k, v in late.items() if k != "timed_from"}  # a record of before timed_from: last leg only
    assert loop_cost(old) == (8.0, 0)


def test_an_interrupted_run_keeps_its_record_when_the_pipeline_deletes_record_json(tmp_path):
    out = tmp_path / "run"
    first = run_scene(SCENES / "sedov.yaml", out, overrides=SEDOV_SMALL, stop_after_steps=5)
    (out / "record.json").unlink()  # what Snakemake does to the output of a job that failed
    kept = json.loads((out / ".last_record.json").read_text())
    assert kept["status"] == "interrupted" and kept["steps"] == first["steps"] == 5
    assert kept["wall_s"] > 0 and kept["health"] == first["health"]
    resumed = run_scene(SCENES / "sedov.yaml", out, overrides=SEDOV_SMALL, resume=True)
    assert resumed["status"] == "completed" and resumed["resumed_from"] == "checkpoint.h5"
    assert json.loads((out / ".last_record.json").read_text()) == json.loads((out / "record.json").read_text())


def test_sigterm_interrupts_and_resume_completes(tmp_path):
    out = tmp_path / "run"
    args = [sys.executable, "-m", "lmcb.cli", "run", str(SCENES / "sedov.yaml"), "--out", str(out),
            "--set", "initial_conditions.n_side=20", "--set", "time.t_end=0.03"]
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while not (out / "snapshots" / "snap_00001.h5").exists():
        assert proc.poll() is None, proc.communicate()
        assert time.time() < deadline
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=300)
    record = json.loads((out / "record.json").read_text())
    # SIGTERM is sent at t = 0.01 of 0.03, seconds before the run could end.
    assert proc.returncode == 3  # lmcb.cli.EXIT_INTERRUPTED
    assert record["status"] == "interrupted" and "SIGTERM" in record["error"]
    assert checkpoint.exists(out)
    res = subprocess.run(args + ["--resume"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert json.loads((out / "record.json").read_text())["status"] == "completed"
    whole = run_scene(SCENES / "sedov.yaml", tmp_path / "whole",
                      overrides=[("initial_conditions.n_side", 20), ("time.t_end", 0.03)])
    assert whole["status"] == "completed"
    _assert_same_snapshots(tmp_path / "whole", out)


def test_corrupt_checkpoint_falls_back_then_refuses(tmp_path):
    out = tmp_path / "run"
    run_scene(SCENES / "sedov.yaml", out, overrides=SEDOV_SMALL, stop_after_steps=9)
    assert (out / checkpoint.PREVIOUS).exists()
    current = out / checkpoint.CURRENT
    current.write_bytes(current.read_bytes()[: current.stat().st_size // 2])  # truncated
    resumed = run_scene(SCENES / "sedov.yaml", out, overrides=SEDOV_SMALL, resume=True, stop_after_steps=1)
    assert resumed["resumed_from"] == checkpoint.PREVIOUS
    # Both corrupt: a clear error and nothing in the directory touched (but the lock file, which
    # the refused run held while it looked: lmcb.engine.rundir).
    for name in (checkpoint.CURRENT, checkpoint.PREVIOUS):
        (out / name).write_bytes(b"not an HDF5 file")

    def state():
        return {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.name != LOCK}

    before = state()
    res = subprocess.run([sys.executable, "-m", "lmcb.cli", "run", str(SCENES / "sedov.yaml"), "--out", str(out),
                          "--resume"] + [f"--set={k}={v}" for k, v in SEDOV_SMALL],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 2
    assert "no usable checkpoint" in res.stderr and "corrupt" in res.stderr
    assert state() == before


def _rewrite_without(path, name):
    """Rewrite checkpoint ``path`` as a version that did not keep the array ``name`` would have."""
    import types

    import h5py

    with h5py.File(path, "r") as f:
        scene_yaml, n, next_id = f.attrs["scene_yaml"], int(f.attrs["n"]), int(f.attrs["next_id"])
        arrays = {k: f["particles"][k][...] for k in f["particles"] if k != name}
        clock = dict(f["clock"].attrs)
        loop = {k: f["loop"][k][...] for k in f["loop"]}
    older = types.SimpleNamespace(n=n, next_id=next_id, fields=list(arrays), **arrays)
    checkpoint.save(path.parent, older, clock, loop, scene_yaml)


def test_a_checkpoint_lacking_a_derived_array_of_a_later_version_resumes_bit_identical(tmp_path, caplog):
    """A checkpoint written before the code derived ``vrate`` (the viscous step's rate) resumes: every
    particle was evaluated at the state a checkpoint holds, so one evaluation of it gives the array
    (and the stored derivatives again); the run reaches the uninterrupted run's state bit for bit."""
    viscous = SEDOV_SMALL + [("physics.viscosity.model", "constant"), ("physics.viscosity.nu_shear", 1e-4),
                             ("time.block_levels", 2)]
    whole = run_scene(SCENES / "sedov.yaml", tmp_path / "whole", overrides=viscous)
    first = run_scene(SCENES / "sedov.yaml", tmp_path / "split", overrides=viscous, stop_after_steps=5)
    assert whole["status"] == "completed" and first["status"] == "interrupted"
    _rewrite_without(tmp_path / "split" / checkpoint.CURRENT, "vrate")
    second = run_scene(SCENES / "sedov.yaml", tmp_path / "split", overrides=viscous, resume=True)
    assert second["status"] == "completed" and second["steps"] == whole["steps"]
    assert "lacks the derived arrays vrate" in caplog.text
    _assert_same_snapshots(tmp_path / "whole", tmp_path / "split")
    # an array the state itself is made of is not derived: refused, named
    _rewrite_without(tmp_path / "split" / checkpoint.CURRENT, "eint")
    (tmp_path / "split" / checkpoint.PREVIOUS).unlink()
    with pytest.raises(checkpoint.CheckpointError, match=r"lacks particle arrays \['eint'\]"):
        run_scene(SCENES / "sedov.yaml", tmp_path / "split", overrides=viscous + [("time.t_end", 0.04)], resume=True)


def test_resume_refuses_a_checkpoint_of_another_scene(tmp_path):
    out = tmp_path / "run"
    run_scene(SCENES / "sedov.yaml", out, overrides=SEDOV_SMALL, stop_after_steps=3)
    with pytest.raises(checkpoint.CheckpointError, match="different scene"):
        run_scene(SCENES / "sedov.yaml", out, overrides=SEDOV_SMALL + [("physics.av.alpha", 0.5)], resume=True)


def test_resume_may_change_the_time_integration_and_records_when(tmp_path):
    """Global step for 7 steps, then block steps (L = 2) across two more legs: the run completes, its
    energy stays within the bound of the block-step Sedov test (1e-3), and record.json says when the
    integration changed — once, however many legs follow."""
    out = tmp_path / "run"
    block = SEDOV_SMALL + [("time.block_levels", 2)]
    first = run_scene(SCENES / "sedov.yaml", out, overrides=SEDOV_SMALL, stop_after_steps=7)
    assert first["status"] == "interrupted" and first["integration_changes"] == []
    second = run_scene(SCENES / "sedov.yaml", out, overrides=block, resume=True, stop_after_steps=3)
    assert second["status"] == "interrupted"
    third = run_scene(SCENES / "sedov.yaml", out, overrides=block, resume=True)
    assert third["status"] == "completed" and third["health"]["energy_error"] < 1e-3
    (change,) = third["integration_changes"]
    assert change["key"] == "time.block_levels" and (change["from"], change["to"]) == (0, 2)
    assert change["step"] == 7 and change["t"] == pytest.approx(first["t_reached"], rel=0, abs=0)
    assert third["config"]["time"]["block_levels"] == 2
    assert [(leg["t"], leg["step"]) for leg in third["legs"]] == [(0.0, 0), (first["t_reached"], 7),
                                                                  (second["t_reached"], second["steps"])]


def test_resume_from_block_steps_back_to_the_global_step(tmp_path):
    """The reverse switch: a block-step checkpoint (its per-cycle fields saved) resumes on the global
    step, which ignores them; the run completes within the same energy bound and records the change."""
    out = tmp_path / "run"
    block = SEDOV_SMALL + [("time.block_levels", 2)]
    first = run_scene(SCENES / "sedov.yaml", out, overrides=block, stop_after_steps=2)
    assert first["status"] == "interrupted"
    second = run_scene(SCENES / "sedov.yaml", out, overrides=SEDOV_SMALL, resume=True)
    assert second["status"] == "completed" and second["health"]["energy_error"] < 1e-3
    (change,) = second["integration_changes"]
    assert (change["from"], change["to"]) == (2, 0) and change["t"] == first["t_reached"]
    assert second["config"]["time"]["block_levels"] == 0


def test_a_resume_may_extend_or_end_a_run_earlier(tmp_path):
    """time.t_end is resumable: a run stopped at t_end = 0.01 and resumed with 0.02 reaches the state
    of one run straight to 0.02, bit for bit (0.01 is one of both runs' snapshot times), and records
    the change; an earlier t_end not before the checkpoint ends the run there; one before it is
    refused, naming the times."""
    whole = run_scene(SCENES / "sedov.yaml", tmp_path / "whole", overrides=SEDOV_SMALL)
    short = SEDOV_SMALL + [("time.t_end", 0.01)]
    first = run_scene(SCENES / "sedov.yaml", tmp_path / "extended", overrides=short)
    assert first["status"] == "completed" and first["t_reached"] == pytest.approx(0.01)
    second = run_scene(SCENES / "sedov.yaml", tmp_path / "extended", overrides=SEDOV_SMALL, resume=True)
    assert second["status"] == "completed" and second["steps"] == whole["steps"]
    _assert_same_snapshots(tmp_path / "whole", tmp_path / "extended")
    (change,) = second["integration_changes"]
    assert (change["key"], change["from"], change["to"]) == ("time.t_end", 0.01, 0.02)
    assert second["t_end"] == 0.02 and len(second["legs"]) == 2

    stopped = run_scene(SCENES / "sedov.yaml", tmp_path / "ended", overrides=SEDOV_SMALL, stop_after_steps=7)
    t_stop = stopped["t_reached"]
    assert stopped["status"] == "interrupted" and 0.005 < t_stop < 0.015
    ended = run_scene(SCENES / "sedov.yaml", tmp_path / "ended", overrides=SEDOV_SMALL + [("time.t_end", 0.015)],
                      resume=True)
    assert ended["status"] == "completed" and ended["t_reached"] == pytest.approx(0.015)
    with pytest.raises(checkpoint.CheckpointError, match=r"lies outside .*time.t_end = 0.005"):
        run_scene(SCENES / "sedov.yaml", tmp_path / "ended", overrides=SEDOV_SMALL + [("time.t_end", 0.005)],
                  resume=True)


def test_the_pipeline_continues_a_completed_run_asked_for_a_later_t_end(tmp_path):
    """--resume-if-same (the pipeline's mode) reruns a completed run asked for again, but continues one
    asked for a later t_end, to the state of a run straight there; a failed run is rerun either way."""
    whole = run_scene(SCENES / "sedov.yaml", tmp_path / "whole", overrides=SEDOV_SMALL)
    short = SEDOV_SMALL + [("time.t_end", 0.01)]
    first = run_scene(SCENES / "sedov.yaml", tmp_path / "run", overrides=short, resume="if-same")
    again = run_scene(SCENES / "sedov.yaml", tmp_path / "run", overrides=short, resume="if-same")
    assert again["status"] == "completed" and again["resumed_from"] is None and again["steps"] == first["steps"]
    longer = run_scene(SCENES / "sedov.yaml", tmp_path / "run", overrides=SEDOV_SMALL, resume="if-same")
    assert longer["resumed_from"] == "checkpoint.h5" and longer["steps"] == whole["steps"]
    assert [c["key"] for c in longer["integration_changes"]] == ["time.t_end"]
    _assert_same_snapshots(tmp_path / "whole", tmp_path / "run")
    # an earlier t_end is not "more of the same run": the pipeline reruns it
    shorter = run_scene(SCENES / "sedov.yaml", tmp_path / "run", overrides=short, resume="if-same")
    assert shorter["resumed_from"] is None and shorter["steps"] == first["steps"]


def test_resumable_changes_admit_the_time_integration_and_t_end_only():
    from lmcb.engine.scene import dump, load_scene, resumable_changes

    base = load_scene(SCENES / "sedov.yaml")
    block = load_scene(SCENES / "sedov.yaml", [("time.block_levels", 3)])
    both = load_scene(SCENES / "sedov.yaml", [("time.block_levels", 3), ("physics.av.alpha", 0.5)])
    assert resumable_changes(dump(base), dump(base)) == []
    assert resumable_changes(dump(base), dump(block)) == [{"key": "time.block_levels", "from": 0, "to": 3}]
    assert resumable_changes(dump(block), dump(base)) == [{"key": "time.block_levels", "from": 3, "to": 0}]
    assert resumable_changes(dump(base), dump(both)) is None
    longer = load_scene(SCENES / "sedov.yaml", [("time.t_end", 2 * base["time"]["t_end"])])
    assert resumable_changes(dump(base), dump(longer)) == [
        {"key": "time.t_end", "from": base["time"]["t_end"], "to": 2 * base["time"]["t_end"]}]
    assert resumable_changes(dump(base), dump(load_scene(SCENES / "sedov.yaml", [("time.c_cfl", 0.1)]))) is None
    # a key two sections deep: the viscous step factor
    longer_viscous_steps = load_scene(SCENES / "sedov.yaml", [("physics.viscosity.c_visc", 1.0)])
    assert resumable_changes(dump(base), dump(longer_viscous_steps)) == [
        {"key": "physics.viscosity.c_visc", "from": 0.25, "to": 1.0}]
    assert resumable_changes(dump(longer_viscous_steps), dump(both)) is None
    # a calibration run continued as the grid's case: only its description differs
    renamed = {**base, "description": base["description"] + " Continued as another study's case."}
    assert resumable_changes(dump(base), dump(renamed)) == [
        {"key": "description", "from": base["description"], "to": renamed["description"]}]


def test_a_checkpoint_from_before_a_defaulted_key_resumes():
    """A scene stored without a key that has since gained a default resolves to today's scene
    (resumable, no changes); one that is no longer valid is not resumable."""
    from lmcb.engine.scene import dump, load_scene, resumable_changes

    base = load_scene(SCENES / "blob.yaml", [("time.t_end", 0.1)])
    older = dump({**base, "time": {k: v for k, v in base["time"].items() if k != "step_length"},
                  "physics": {k: v for k, v in base["physics"].items() if k not in ("xsph_weights", "xsph_continuity")}})
    assert "step_length" not in older and resumable_changes(older, dump(base)) == []
    assert resumable_changes(older.replace("dimension: 3", "dimension: 7"), dump(base)) is None


def test_a_parked_run_resumes_in_another_directory_and_reduces_as_the_whole_run(tmp_path):
    """``lmcb record park`` carries a checkpoint and the time series of the snapshots so far, not the
    snapshots: resumed in a new directory, the run goes on bit for bit (rates, later snapshots), and
    its profile dataset has every time of the uninterrupted run's, with the same values."""
    from lmcb.analysis.reduce import reduce_run
    from lmcb.study import parking
    from lmcb.study.record import RecordError

    whole = run_scene(SCENES / "lmcb.yaml", tmp_path / "whole", overrides=BINARY_BLOCKS)
    first = run_scene(SCENES / "lmcb.yaml", tmp_path / "here", overrides=BINARY_BLOCKS,
                      stop_after_steps=whole["steps"] // 2)
    assert first["status"] == "interrupted"
    root = tmp_path / "results-in-progress"
    entry = parking.park(tmp_path / "here", "smoke/case", root)
    assert 0 < entry["t"] < 3.3 and set(entry["files"]) == {"checkpoint.h5", "scene.yaml", "profiles.partial.nc"}
    there = tmp_path / "there"
    assert parking.unpark("smoke/case", there, root) == entry["t"]
    assert not list_snapshots(there)
    second = run_scene(SCENES / "lmcb.yaml", there, overrides=BINARY_BLOCKS, resume=True)
    assert second["status"] == "completed" and second["steps"] == whole["steps"]
    assert (there / "rates.csv").read_text() == (tmp_path / "whole" / "rates.csv").read_text()
    later = [p.name for p in list_snapshots(there)]
    assert later and later == [p.name for p in list_snapshots(tmp_path / "whole")][-len(later):]
    a, b = reduce_run(tmp_path / "whole"), reduce_run(there)
    assert b.sizes["time"] == a.sizes["time"] == len(list_snapshots(tmp_path / "whole"))
    for name in [v for v in a.data_vars if "time" in a[v].dims]:
        np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
    # Unparking over a run that is further on is refused; parking a completed run is refused.
    with pytest.raises(RecordError, match="not behind the parked one"):
        parking.unpark("smoke/case", there, root)
    with pytest.raises(RecordError, match="has completed"):
        parking.park(there, "smoke/case", root)
    assert parking.remove("smoke/case", root) and not (root / "smoke" / "case").exists()


def test_the_workflow_job_goes_on_from_a_parking_of_its_scene_and_takes_it_further(tmp_path, monkeypatch):
    """``lmcb run-job --parked NAME`` (the rule run_case) unparks into a run directory without a
    checkpoint when the parking ran the job's scene, or the same scene to another end time it has
    not passed, and says so in the job's log; a parking of another scene is left alone."""
    import yaml

    from lmcb.study import jobs, parking

    over = [("injection.delta", 0.01), ("injection.h", 0.01), ("time.block_levels", 3), ("time.t_end", 1.1),
            ("output.dt_snapshot", 0.55), ("output.dt_rates", 0.55), ("injection.opening_measure", "full")]
    first = run_scene(SCENES / "lmcb.yaml", tmp_path / "here", overrides=over, stop_after_steps=40)
    assert first["status"] == "interrupted"
    monkeypatch.chdir(tmp_path)
    parking.park(tmp_path / "here", "smoke/case")
    scene_yaml = (tmp_path / "here" / "scene.yaml").read_text()
    other = yaml.safe_load(scene_yaml)
    other["time"]["c_cfl"] = 0.2
    said = jobs._unpark_if_same("smoke/case", yaml.safe_dump(other), tmp_path / "a")
    assert said.startswith("results-in-progress/smoke/case: parked with another scene")
    assert not (tmp_path / "a" / "checkpoint.h5").exists()
    earlier = dict(other, time=dict(other["time"], c_cfl=yaml.safe_load(scene_yaml)["time"]["c_cfl"], t_end=0.05))
    assert parking.resumes_as("smoke/case", yaml.safe_dump(earlier)).startswith("parked at t = ")
    assert jobs.run_scene_job(scene_yaml, tmp_path / "b", tmp_path / "b.log", parked="smoke/case") == 0
    assert "resumed from its parked checkpoint at t = " in (tmp_path / "b.log").read_text()
    assert json.loads((tmp_path / "b" / "record.json").read_text())["resumed_from"] == "checkpoint.h5"
    # a parking resumes as the same scene run further (the paper profile's first time units, then on)
    further = dict(earlier, time=dict(earlier["time"], t_end=1.65))
    assert parking.resumes_as("smoke/case", yaml.safe_dump(further)) is None
    assert jobs.run_scene_job(yaml.safe_dump(further), tmp_path / "c", tmp_path / "c.log", parked="smoke/case") == 0
    done = json.loads((tmp_path / "c" / "record.json").read_text())
    assert done["status"] == "completed" and done["t_end"] == 1.65
    assert [c["key"] for c in done["integration_changes"]] == ["time.t_end"]


def test_load_checkpoint_gives_the_state_a_resume_would_and_writes_nothing(tmp_path):
    """``load_checkpoint`` (analyses of a run's state) reads the run's newest checkpoint: the same
    particles, time and counters a resume starts from, and the run directory is left as it was."""
    import h5py

    from lmcb.engine.run import load_checkpoint

    out = tmp_path / "run"
    rec = run_scene(SCENES / "sedov.yaml", out, overrides=SEDOV_SMALL, stop_after_steps=7)
    assert rec["status"] == "interrupted"
    before = {p.name: (p.stat().st_mtime_ns, p.stat().st_size) for p in out.iterdir()}
    sim = load_checkpoint(out)
    assert {p.name: (p.stat().st_mtime_ns, p.stat().st_size) for p in out.iterdir()} == before
    with h5py.File(out / "checkpoint.h5", "r") as f:
        assert sim.t == f["clock"].attrs["t"] and sim.step_count == f["clock"].attrs["step"] == 7
        assert sim.p.n == f.attrs["n"]
        assert np.array_equal(sim.p.pos[:sim.p.n], f["particles/pos"][()])
        assert np.array_equal(sim.p.eint[:sim.p.n], f["particles/eint"][()])
    with pytest.raises(FileNotFoundError, match="no checkpoint"):
        load_checkpoint(tmp_path)


def test_energy_csv_is_the_budget_record_json_reports_at_every_rate_sample(tmp_path):
    """energy.csv (``lmcb.engine.run.ENERGY_COLUMNS``) has a row at each row of rates.csv; each row's
    columns add up to its own signed budget error, whose last magnitude is record.json's
    ``health.energy_error``; the energy carried out by accreted and lost particles is that of
    record.json's accounting, and the counters only grow. The reduction carries it into profiles.nc."""
    import pandas as pd

    from lmcb.analysis.reduce import reduce_run
    from lmcb.engine.run import ENERGY_COLUMNS

    rec = run_scene(SCENES / "lmcb.yaml", tmp_path / "run", overrides=BINARY_BLOCKS)
    energy = pd.read_csv(tmp_path / "run" / "energy.csv")
    rates = pd.read_csv(tmp_path / "run" / "rates.csv")
    assert tuple(energy.columns) == ENERGY_COLUMNS and np.array_equal(energy["time"], rates["time"])
    e_in = energy["initial"] + energy["injected"]
    e_out = energy["kinetic"] + energy["thermal"] + energy["potential"] + energy["accreted"] + energy["lost"]
    rows = e_in != 0
    # the row's own numbers, printed to 10 digits: their sum reproduces its error to ~1e-9 of |E_in|
    assert np.allclose((e_out - e_in)[rows] / e_in[rows].abs(), energy["budget_error"][rows], rtol=0, atol=1e-8)
    last = energy.iloc[-1]
    assert abs(last["budget_error"]) == pytest.approx(rec["health"]["energy_error"], rel=1e-9)
    for k in ("accreted", "lost", "injected"):
        assert last[k] == pytest.approx(rec["accounting"][k]["energy"], rel=1e-9, abs=0)
    assert rec["accounting"]["accreted"]["count"] > 0 and last["accreted"] != 0
    assert (np.diff(energy["particle_steps"]) >= 0).all() and (np.diff(energy["rejected_steps"]) >= 0).all()
    assert last["particle_steps"] == rec["particle_steps"] and last["rejected_steps"] == rec["health"]["rejected_steps"]
    ds = reduce_run(tmp_path / "run")
    assert np.array_equal(ds["budget_error"].values, energy["budget_error"].to_numpy(), equal_nan=True)
    assert ds["energy_time"].size == len(energy) and ds["energy_kinetic"].attrs["units"].endswith(" erg")
