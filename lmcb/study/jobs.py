"""The workflow's jobs: one SPH run as a pipeline job, and the resources a job asks a scheduler for.

``run_scene_job`` is what the rules ``run_case`` and ``calibration_run`` do (``lmcb run-job``): write
the resolved scene to ``DIR/case.yaml``, ``lmcb run`` it resuming a checkpoint of the same scene
(``--resume-if-same``), a health failure recorded as a result (``--failure-ok``). Its output goes to
the job's log and is appended to ``DIR/history.log``: Snakemake empties a job's log before rerunning
the job, so the log of a resumed run holds its last leg only, and the history (not an output, never
removed) keeps every leg, each headed by the time it started.

``job_resources`` reads ``workflow/resources.yaml``: threads, memory and wall time of one run per
profile, times a factor per case family (the Werf and viscous Werf cases run tens of times longer
than a compact-kernel case at the same profile), capped at the longest job a cluster gives; a run
longer than that is continued by the next attempt from its checkpoint (a SLURM time limit sends
SIGTERM, ``lmcb run`` writes a checkpoint, the job fails and Snakemake's ``retries`` resubmit it).
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import jsonschema
import yaml

from lmcb import caseid

_RESOURCE = {"type": "object", "additionalProperties": False,
             "properties": {"threads": {"type": "integer", "minimum": 1},
                            "mem_mb": {"type": "integer", "minimum": 100},
                            "runtime": {"type": "number", "exclusiveMinimum": 0}}}
SCHEMA = {
    "type": "object",
    "additionalProperties": False,
    "required": ["profiles", "families", "max_runtime"],
    "properties": {
        "profiles": {"type": "object", "additionalProperties": {**_RESOURCE, "required": ["threads", "mem_mb", "runtime"]}},
        "families": {
            "type": "array",
            "items": {"type": "object", "additionalProperties": False, "required": ["name", "when"],
                      "properties": {"name": {"type": "string"},
                                     "when": {"type": "object",
                                              "additionalProperties": False,
                                              "properties": {"kernel": {"type": "array", "items": {"type": "string"}},
                                                             "viscous": {"type": "boolean"},
                                                             "dissipation": {"type": "array",
                                                                             "items": {"type": "string"}}}},
                                     "runtime": {"type": "number", "exclusiveMinimum": 0},
                                     "mem_mb": {"type": "number", "exclusiveMinimum": 0}}},
        },
        "max_runtime": {"type": "integer", "minimum": 1},
        "profile_max_runtime": {"type": "object", "additionalProperties": {"type": "integer", "minimum": 1}},
    },
}


class ResourcesError(ValueError):
    """The resources file is malformed or has no entry for a profile."""


def load_resources(path) -> dict:
    spec = yaml.safe_load(Path(path).read_text())
    try:
        jsonschema.validate(spec, SCHEMA)
    except jsonschema.ValidationError as exc:
        raise ResourcesError(f"{path}: {exc.message}") from None
    return spec


def family(spec: dict, case: str) -> dict:
    """The first family of ``spec`` whose ``when`` matches the case id (an empty ``when`` matches all)."""
    axes = caseid.parse(case)
    for fam in spec["families"]:
        when = fam["when"]
        if "kernel" in when and axes.kernel not in when["kernel"]:
            continue
        if "dissipation" in when and axes.dissipation not in when["dissipation"]:
            continue
        if "viscous" in when and (axes.viscosity != "inviscid") != when["viscous"]:
            continue
        return fam
    return {"name": "default", "when": {}}


def job_resources(spec: dict, case: str, profile: str, threads: int | None = None) -> dict:
    """Threads, mem_mb and runtime (minutes) of one run of ``case`` at ``profile``.

    The profile's base times the family's factors; the runtime is capped at the profile's
    ``profile_max_runtime`` or else ``max_runtime`` (the run then goes on in the next attempt, from
    its checkpoint). ``threads`` overrides the
    profile's (the workflow's ``threads_per_case``).
    """
    try:
        base = spec["profiles"][profile]
    except KeyError:
        raise ResourcesError(f"no job resources for profile {profile!r}; listed: "
                             f"{', '.join(spec['profiles'])}") from None
    fam = family(spec, case)
    return {"threads": int(threads or base["threads"]),
            "mem_mb": int(round(base["mem_mb"] * fam.get("mem_mb", 1))),
            "runtime": int(min(round(base["runtime"] * fam.get("runtime", 1)),
                               spec.get("profile_max_runtime", {}).get(profile, spec["max_runtime"])))}


def _unpark_if_same(name: str, scene_yaml: str, run_dir: Path) -> str | None:
    """Copy the parking ``name`` into ``run_dir`` when it has no checkpoint and the parking's scene
    resumes as ``scene_yaml`` (``lmcb.study.parking.resumes_as``: the same scene but for the keys a
    resume may change, e.g. a run parked at the paper profile's first 10 time units goes on to 100);
    the sentence for the job's log when it did."""
    from lmcb.engine import checkpoint
    from lmcb.study import parking

    if checkpoint.exists(run_dir) or name not in parking.read_manifest(parking.ROOT)["runs"]:
        return None
    why_not = parking.resumes_as(name, scene_yaml)
    if why_not:
        return f"{parking.ROOT}/{name}: {why_not}, not resumed (the run starts from t = 0)"
    t = parking.unpark(name, run_dir)
    return f"{parking.ROOT}/{name}: resumed from its parked checkpoint at t = {t:.6g}"


def run_scene_job(scene_yaml: str, run_dir, log_path, threads: int = 1, parked: str | None = None) -> int:
    """``lmcb run`` of a resolved scene in ``run_dir`` (its case.yaml), resuming a checkpoint of the
    same scene; a health failure is a result (record.json says failed), an interrupt or a bad scene
    is not. Returns the run's exit status.

    ``parked`` names a run in progress (``lmcb.study.parking``, e.g. ``paper/<case_id>``): when
    ``run_dir`` has no checkpoint of its own and the parking ran this scene, the run goes on from
    the parked checkpoint instead of from the start.

    SIGTERM and SIGINT (a SLURM time limit, a cancel, Ctrl-C) are passed on to the run, which
    writes a checkpoint and stops at the end of its step, and this process keeps copying its output
    until it has: the next attempt resumes from there.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    scene_file = run_dir / "case.yaml"
    scene_file.write_text(scene_yaml)
    resumed = _unpark_if_same(parked, scene_yaml, run_dir) if parked else None
    cmd = [sys.executable, "-m", "lmcb.cli", "run", str(scene_file), "--out", str(run_dir), "--resume-if-same",
           "--failure-ok"]
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads)}
    with open(log_path, "w") as log, open(run_dir / "history.log", "a") as history:
        history.write(f"=== {time.strftime('%Y-%m-%d %H:%M:%S')} lmcb run {scene_file} --out {run_dir} "
                      f"--resume-if-same --failure-ok\n")
        if resumed is not None:
            history.write(resumed + "\n")
            log.write(resumed + "\n")
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)

        def forward(signum, frame):
            proc.send_signal(signum)

        previous = {s: signal.signal(s, forward) for s in (signal.SIGTERM, signal.SIGINT)}
        try:
            for line in proc.stdout:
                for out in (log, history):
                    out.write(line)
                    out.flush()
            return proc.wait()
        finally:
            for s, handler in previous.items():
                signal.signal(s, handler)
