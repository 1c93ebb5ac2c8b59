"""The workflow's jobs (lmcb.study.jobs): the resources a run asks a scheduler for, per profile and
case family, and ``lmcb run-job``, the run rules' command, which passes a scheduler's SIGTERM on to
the run (a checkpoint) so that the next attempt resumes it (issue 28)."""
import json
import signal
import subprocess
import sys
import time

import pytest

from lmcb.engine import checkpoint
from lmcb.engine.yamlio import load_yaml
from lmcb.study import jobs

from conftest import ROOT, SCENES

RESOURCES = jobs.load_resources(ROOT / "workflow" / "resources.yaml")


def test_smoke_and_quick_cases_ask_for_little_and_paper_cases_are_capped():
    for case in ("cubic-const-av-g1.1-inviscid", "erf-const-av-refine-g1.01-inviscid",
                 "erf-const-eos_damping-refine-g1.1-ns2e-05"):
        smoke, quick, paper = (jobs.job_resources(RESOURCES, case, p) for p in ("smoke", "quick", "paper"))
        assert smoke["threads"] == 1 and smoke["runtime"] <= 15 and smoke["mem_mb"] <= 2000, smoke
        assert quick["threads"] == 1 and quick["runtime"] <= 8 * 60, quick
        assert paper["runtime"] <= RESOURCES["max_runtime"] and paper["threads"] >= 2, paper
    # the families: Werf and viscous Werf take longer than a compact kernel at the same profile
    rt = {c: jobs.job_resources(RESOURCES, c, "quick")["runtime"] for c in
          ("cubic-const-av-g1.1-inviscid", "erf-const-av-g1.1-inviscid", "erf-const-eos_damping-refine-g1.1-ns2e-05")}
    assert rt["cubic-const-av-g1.1-inviscid"] < rt["erf-const-av-g1.1-inviscid"] \
        < rt["erf-const-eos_damping-refine-g1.1-ns2e-05"]
    assert jobs.family(RESOURCES, "erf-const-eos_damping-refine-g1.01-ns2e-05")["name"] == "werf-viscous"
    assert jobs.job_resources(RESOURCES, "cubic-const-av-g1.1-inviscid", "paper", threads=2)["threads"] == 2
    with pytest.raises(jobs.ResourcesError, match="no job resources for profile 'huge'"):
        jobs.job_resources(RESOURCES, "cubic-const-av-g1.1-inviscid", "huge")


def test_run_job_passes_sigterm_to_the_run_and_the_next_attempt_resumes(tmp_path):
    scene = load_yaml((SCENES / "sedov.yaml").read_text())
    scene["initial_conditions"]["n_side"] = 20
    scene["time"]["t_end"] = 0.03
    import yaml

    text = yaml.safe_dump(scene, sort_keys=False)
    out, log = tmp_path / "case", tmp_path / "run.log"
    args = [sys.executable, "-m", "lmcb.cli", "run-job", "--scene-yaml", text, "--out", str(out), "--log", str(log)]
    proc = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while not (out / "snapshots" / "snap_00001.h5").exists():
        assert proc.poll() is None, proc.communicate()
        assert time.time() < deadline
        time.sleep(0.05)
    proc.send_signal(signal.SIGTERM)  # to the wrapper, as SLURM's time limit signals the job's processes
    proc.communicate(timeout=300)
    assert proc.returncode == 3  # lmcb run's EXIT_INTERRUPTED, passed through
    assert json.loads((out / "record.json").read_text())["status"] == "interrupted" and checkpoint.exists(out)
    assert "SIGTERM received" in log.read_text()
    res = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert json.loads((out / "record.json").read_text())["status"] == "completed"
    history = (out / "history.log").read_text()
    assert history.count("=== ") == 2 and "resumed from checkpoint" in history
    assert "resumed from checkpoint" in log.read_text() and "SIGTERM" not in log.read_text()  # the log: last leg
