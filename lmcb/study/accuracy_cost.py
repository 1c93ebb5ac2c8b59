"""The accuracy-cost study (SPEC §9): its study file, its jobs, and the runs behind them.

The study is declared in ``experiments/accuracy_cost.yaml`` (choices, problems, resolution
profiles) and run by ``snakemake accuracy_cost`` (``workflow/rules/accuracy_cost.smk``):

* :func:`run_job` — one (choice, problem, resolution): the problem's scene with the choice's
  physics, run after an in-process warm-up (so that the timed loop excludes numba's compilation
  and cache loading), compared with its exact solution; writes a small JSON.
* :func:`cost_bench` — every choice stepped on one 3D periodic lattice at equal particle number,
  interleaved round-robin in one process (median of the rounds), so that the load of this
  shared machine hits all choices alike: the cost ratios the verdict rests on.
* :func:`collect` — the table (CSV + Markdown), the cost-accuracy plot with its Pareto front,
  and the verdict on the paper's claim that Werf costs 4-5x the compact kernels (§3.2, §5.1),
  measured and judged by ``lmcb.analysis.accuracy_cost``.
"""
from __future__ import annotations

import json
import logging
import math
import os
import shutil
import socket
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lmcb.analysis.accuracy_cost import (PROBLEMS, StudyError, lmcb_runs, markdown, plot_pareto, problem_errors,
                                         sedov_pairs, snapshot_neighbours, table_a1_summary, table_rows,
                                         verdict_numbers, verdict_paragraph)
from lmcb.caseid import ADAPTIVE_TAG, bench_name, case_of_choice, choice_id, format_resolution, job_name
from lmcb.engine.atomic import jsonable, write_text_atomic

__all__ = ["PROBLEMS", "StudyError", "Choice", "choice_id", "collect", "cost_bench", "format_resolution",
           "job_path", "jobs", "load_study", "profile_choices", "profile_spec", "run_job", "scene_overrides",
           "scene_path", "skipped_jobs"]

log = logging.getLogger("lmcb.accuracy_cost")

#: Steps of the untimed warm-up run before the timed one (loads every compiled function).
WARMUP_STEPS = 2


@dataclass(frozen=True)
class Choice:
    """One point of kernel x adaptivity x dissipation x refine (SPEC §2, §4-5)."""

    id: str
    kernel: str
    adaptive: str
    dissipation: str
    refine: bool
    problems: tuple


def load_study(path) -> dict:
    """Read and check the study file (its problems' scenes are relative to it); returns a dict with ``choices`` as :class:`Choice` objects.

    Raises :class:`StudyError` naming the entry at fault (unknown kernel or problem, an id that
    does not spell its choice, a profile without three increasing resolutions per problem, ...).
    """
    import yaml

    from lmcb.engine.kernels import KERNELS

    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise StudyError(f"study file {path}: {exc}") from None
    for key in ("h_scale", "choices", "problems", "profiles", "claim", "table_a1_spacings", "eos_damping_k"):
        if key not in (raw or {}):
            raise StudyError(f"study file {path}: missing key {key!r}")
    unknown = sorted(set(raw["problems"]) - set(PROBLEMS))
    if unknown:
        raise StudyError(f"{path}: problems {unknown} unknown (known: {', '.join(PROBLEMS)})")
    choices = {}
    for cid, c in raw["choices"].items():
        if c.get("kernel") not in KERNELS:
            raise StudyError(f"{path}: choice {cid}: kernel {c.get('kernel')!r} is not one of {', '.join(KERNELS)}")
        if c["kernel"] not in raw["h_scale"]:
            raise StudyError(f"{path}: choice {cid}: kernel {c['kernel']} has no h_scale entry")
        if c.get("adaptive", "constant") not in ADAPTIVE_TAG:
            raise StudyError(f"{path}: choice {cid}: adaptive {c.get('adaptive')!r} is not constant or asph")
        choice = Choice(cid, c["kernel"], c.get("adaptive", "constant"), c.get("dissipation", "av"),
                        bool(c.get("refine", False)), tuple(c.get("problems", ())))
        spelled = choice_id(choice.kernel, choice.adaptive, choice.dissipation, choice.refine)
        if spelled != cid:
            raise StudyError(f"{path}: choice {cid!r} should be named {spelled!r} (kernel-adaptive-dissipation[-refine])")
        bad = sorted(set(choice.problems) - set(raw["problems"]))
        if bad:
            raise StudyError(f"{path}: choice {cid}: problems {bad} are not defined under `problems`")
        choices[cid] = choice
    for name, prof in raw["profiles"].items():
        for cid in prof.get("choices") or ():
            if cid not in choices:
                raise StudyError(f"{path}: profile {name}: choice {cid!r} is not defined under `choices`")
        for problem in raw["problems"]:
            res = (prof.get(problem) or {}).get("resolutions")
            if not res or len(res) < 2 or any(b <= a for a, b in zip(res, res[1:])) or min(res) <= 0:
                raise StudyError(f"{path}: profile {name}: {problem}.resolutions must be at least two "
                                 f"increasing positive numbers (got {res})")
        if "bench" not in prof:
            raise StudyError(f"{path}: profile {name}: no `bench` settings")
        for entry in prof.get("skip") or ():
            parts = str(entry).split("/")
            ok = (len(parts) == 3 and parts[0] in choices and parts[1] in choices[parts[0]].problems
                  and parts[2] in [format_resolution(r) for r in prof[parts[1]]["resolutions"]])
            if not ok:
                raise StudyError(f"{path}: profile {name}: skip entry {entry!r} is not CHOICE/PROBLEM/RESOLUTION "
                                 "of a job of the profile")
    claim = raw["claim"]
    for cid in [claim["werf"], *claim["compact"]]:
        if cid not in choices:
            raise StudyError(f"{path}: claim: choice {cid!r} is not defined under `choices`")
    return {**raw, "choices": choices, "path": str(path)}


def profile_spec(study: dict, profile: str) -> dict:
    """The study's settings of one profile (a clear error for an unknown one)."""
    if profile not in study["profiles"]:
        raise StudyError(f"profile {profile!r} is not in {study['path']} (known: {', '.join(study['profiles'])})")
    return study["profiles"][profile]


def profile_choices(study: dict, profile: str) -> list[Choice]:
    """The choices a profile runs (its ``choices`` list, else all), in the study file's order."""
    wanted = profile_spec(study, profile).get("choices")
    return [c for cid, c in study["choices"].items() if not wanted or cid in wanted]


def skipped_jobs(study: dict, profile: str) -> set[tuple[str, str, str]]:
    """The (choice, problem, resolution label) a profile skips (its ``skip`` list: too long for it)."""
    return {tuple(str(e).split("/")) for e in profile_spec(study, profile).get("skip") or ()}


def jobs(study: dict, profile: str) -> list[tuple[str, str, str]]:
    """Every (choice id, problem, resolution label) of a profile but its skipped ones: one Snakemake job each."""
    prof = profile_spec(study, profile)
    skip = skipped_jobs(study, profile)
    return [job for c in profile_choices(study, profile) for problem in c.problems
            for job in ((c.id, problem, format_resolution(r)) for r in prof[problem]["resolutions"]) if job not in skip]


def job_path(root, choice: str, problem: str, resolution) -> Path:
    """Where the job's JSON goes under ``root`` (``results/<profile>/accuracy_cost``)."""
    return Path(root) / "runs" / choice / f"{problem}-{format_resolution(resolution)}.json"


def physics_overrides(study: dict, choice: Choice, base_h_factor: float) -> list[tuple[str, object]]:
    """Scene overrides that give a scene the choice's physics, with the kernel's h (``h_scale``)."""
    out = [("physics.kernel", choice.kernel), ("physics.adaptive", choice.adaptive),
           ("physics.dissipation", choice.dissipation), ("physics.refine", choice.refine),
           ("initial_conditions.h_factor", base_h_factor * float(study["h_scale"][choice.kernel]))]
    if choice.dissipation == "eos_damping":
        out.append(("physics.eos_damping.k", float(study["eos_damping_k"])))
    return out


def scene_overrides(study: dict, choice_name: str, problem: str, resolution, profile: str) -> list[tuple[str, object]]:
    """The ``(key.path, value)`` overrides of the problem's scene for one job.

    Only the first and last snapshots (and checkpoints) are written (``dt_snapshot = t_end``):
    the measures need the final state, and fewer files keep the loop's timing the loop's.
    """
    choice = study["choices"][choice_name]
    prob = study["problems"][problem]
    prof = profile_spec(study, profile)[problem]
    res = float(resolution)
    value = 1.0 / res if prob.get("inverse") else int(round(res))
    out = [("name", job_name(choice.id, problem, res))]
    out += [(k, v) for k, v in (prob.get("set") or {}).items()]
    out += physics_overrides(study, choice, float(prob["h_factor"]))
    out.append((prob["resolution_key"], value))
    base = _scene_times(study, problem)
    t_end = float(prof["t_end"]) if "t_end" in prof else base["t_end"]
    out.append(("time.t_end", t_end))
    if "max_steps" in prof:
        out.append(("time.max_steps", int(prof["max_steps"])))
    # dt_rates keeps the scene's output cadence as the cap on the step (Run's dt_max), so that a
    # coarse run takes the steps the verification scene would; rates rows cost nothing.
    out += [("output.dt_snapshot", t_end), ("output.dt_rates", min(base["dt_out"], t_end))]
    return out


def _scene_times(study: dict, problem: str) -> dict:
    """t_end and the output cadence (min of dt_snapshot, dt_rates) of the problem's own scene."""
    from lmcb.engine.scene import load_yaml

    scene = load_yaml(scene_path(study, problem).read_text())
    out = scene.get("output") or {}
    cadence = min(float(out.get("dt_snapshot", math.inf)), float(out.get("dt_rates", math.inf)))
    return {"t_end": float(scene["time"]["t_end"]), "dt_out": cadence}


def scene_path(study: dict, problem: str) -> Path:
    return Path(study["path"]).parent / study["problems"][problem]["scene"]


# --- one job -----------------------------------------------------------------------------------------
def run_job(study: dict, choice_name: str, problem: str, resolution, profile: str, out_json) -> dict:
    """Run one (choice, problem, resolution) and write its JSON (atomically); returns the dict.

    The scene first runs ``WARMUP_STEPS`` steps untimed in a scratch directory, in this process,
    so that every compiled function is loaded; the timed run's loop (``wall_s - compile_s``) is
    then the integration alone. A run that fails a health check, or hits an internal error of
    the engine, is a result: its status and message go into the JSON (and the table). A scene
    the engine refuses (a combination it does not allow) is recorded as ``refused``.
    """
    from lmcb.engine.provenance import code_version
    from lmcb.engine.run import Run
    from lmcb.engine.scene import SceneError, load_scene
    from lmcb.engine.snapshots import list_snapshots

    out_json = Path(out_json)
    run_dir = out_json.with_suffix("")
    choice = study["choices"][choice_name]
    result = {"choice": choice.id, "kernel": choice.kernel, "adaptive": choice.adaptive,
              "dissipation": choice.dissipation, "refine": choice.refine, "problem": problem,
              "resolution": float(resolution), "profile": profile, "status": None, "error": None,
              "errors": {}, "host": socket.gethostname(), "code_version": code_version(),
              "numba_threads": _numba_threads()}
    try:
        scene = load_scene(scene_path(study, problem), scene_overrides(study, choice.id, problem, resolution, profile))
    except SceneError as exc:
        result.update(status="refused", error=str(exc))
        _write_json(out_json, result)
        return result
    warm = run_dir.with_name(run_dir.name + ".warmup")
    try:
        Run(scene, warm, stop_after_steps=WARMUP_STEPS, force=True).execute()
    except Exception as exc:  # the timed run below meets it again and records it
        log.warning("%s: warm-up raised %s", run_dir.name, exc)
    shutil.rmtree(warm, ignore_errors=True)
    t0 = time.perf_counter()
    try:
        record = Run(scene, run_dir, force=True).execute()  # the study owns its run directories
    except Exception as exc:  # an internal error of the engine (Run recorded it, then re-raised)
        record = _read_json(run_dir / "record.json") or {}
        record.update(status="error", error=f"{exc.__class__.__name__}: {exc}")
        record.setdefault("wall_s", time.perf_counter() - t0)
    result.update({k: record.get(k) for k in ("status", "error", "t_end", "t_reached", "steps", "particle_steps",
                                              "wall_s", "compile_s", "n_final")})
    result["health"] = record.get("health")
    loop_s = (record.get("wall_s") or 0.0) - (record.get("compile_s") or 0.0)
    steps = record.get("particle_steps") or 0
    result["loop_s"] = loop_s
    result["s_per_particle_step"] = loop_s / steps if steps else None
    snaps = list_snapshots(run_dir)
    if snaps:
        result.update(snapshot_neighbours(snaps[-1]))
        if result["status"] == "completed":
            try:
                result["errors"] = problem_errors(problem, snaps[-1], resolution)
            except Exception as exc:  # a measure that cannot be taken is a failure of the run, shown as such
                result.update(status="failed", error=f"measuring {problem}: {exc.__class__.__name__}: {exc}")
    for name in ("checkpoint.h5", "checkpoint.prev.h5"):  # the study needs no restart; keep the disc small
        (run_dir / name).unlink(missing_ok=True)
    _write_json(out_json, result)
    log.info("%s %s %s: %s, loop %.3g s, %s particle-steps", choice.id, problem, format_resolution(resolution),
             result["status"], loop_s, steps)
    return result


def _numba_threads() -> int | None:
    try:
        import numba

        return int(numba.get_num_threads())
    except Exception:
        return None


# --- the interleaved cost benchmark ----------------------------------------------------------------------
#: The benchmark's state: the Sedov scene's uniform lattice with random velocities of this
#: amplitude (about half the pairs approach, so the AV branch runs) and a uniform eps (c ~ 1).
BENCH_VELOCITY, BENCH_EINT = 0.1, 1.0
#: The benchmark's fixed step, in lattice spacings: the lattice moves 1e-4 of a spacing per step.
BENCH_DT = 1e-3


def _bench_simulation(study: dict, choice: Choice, n_side: int):
    """``n_side``^3 particles on the Sedov scene's periodic unit lattice with the choice's physics.

    The blast is replaced by random velocities (amplitude ``BENCH_VELOCITY``) and a uniform
    eps, so every choice is timed on the same state (equal particles, equal neighbours per
    kernel) at a fixed tiny step; returns ``(simulation, dt)``.
    """
    from lmcb.engine.run import particles_from_scene, physics_from_scene
    from lmcb.engine.scene import load_scene
    from lmcb.engine.simulation import Simulation

    prob = study["problems"]["sedov"]
    overrides = [(k, v) for k, v in (prob.get("set") or {}).items()]
    overrides += physics_overrides(study, choice, float(prob["h_factor"]))
    overrides += [("name", bench_name(choice.id)), (prob["resolution_key"], int(n_side))]
    scene = load_scene(scene_path(study, "sedov"), overrides)
    physics = physics_from_scene(scene)
    particles = particles_from_scene(scene, physics)
    n = particles.n
    rng = np.random.default_rng(1)
    particles.vel[:n] = BENCH_VELOCITY * 2.0 * (rng.random((n, 3)) - 0.5)
    particles.vpred[:n] = particles.vel[:n]
    particles.eint[:n] = BENCH_EINT
    sim = Simulation(physics, particles, t0=0.0, dt_max=scene["time"]["t_end"])
    return sim, BENCH_DT * scene["initial_conditions"]["box"] / n_side


def cost_bench(study: dict, profile: str, out_json=None, choices=None) -> dict:
    """Time every choice of the profile on one 3D lattice, interleaved; returns (and writes) the results.

    Each choice gets its own simulation of the same ``n_side``^3 particles
    (:func:`_bench_simulation`: the Sedov scene's periodic lattice, random velocities, a fixed
    tiny step), each kernel with its
    ``h_scale`` h, so W3, W1 and W2 have equal supports and Werf W3's h: the paper's comparison at
    equal particle number). One warm-up step each, then ``rounds`` rounds in which every choice
    takes at least ``steps`` steps and ``min_round_s`` seconds in turn (the order rotated each
    round; the time floor makes a cheap choice's sample as long as a dear one's, so a time slice
    lost to another process weighs alike); the cost is the median over the rounds of wall time /
    (steps x N). A choice that fails (a health error) is reported with
    its message and left out of the ratios.
    """
    from lmcb.engine.provenance import code_version

    spec = profile_spec(study, profile)["bench"]
    n_side, rounds, steps = int(spec["n_side"]), int(spec["rounds"]), int(spec["steps"])
    min_round_s = float(spec.get("min_round_s", 0.0))
    chosen = choices or profile_choices(study, profile)
    sims, out = {}, {}
    for c in chosen:
        t = time.perf_counter()
        try:
            sim, dt = _bench_simulation(study, c, n_side)
            sim.step(dt)
            sims[c.id] = (sim, dt)
            out[c.id] = {"status": "ok", "error": None, "times": []}
        except Exception as exc:
            out[c.id] = {"status": "failed", "error": f"{exc.__class__.__name__}: {exc}", "times": []}
        out[c.id]["setup_s"] = time.perf_counter() - t
    order = list(sims)
    for r in range(rounds):
        for cid in order[r % len(order):] + order[: r % len(order)] if order else []:
            if out[cid]["status"] != "ok":
                continue
            sim, dt = sims[cid]
            try:
                t, done = time.perf_counter(), 0
                while done < steps or time.perf_counter() - t < min_round_s:
                    sim.step(dt)
                    done += 1
                out[cid]["times"].append((time.perf_counter() - t) / (done * sim.p.n))
                out[cid].setdefault("steps_per_round", []).append(done)
            except Exception as exc:
                out[cid].update(status="failed", error=f"{exc.__class__.__name__} in round {r}: {exc}")
    for cid, (sim, _) in sims.items():
        n = sim.p.n
        o = out[cid]
        o.update(n=int(n), neighbours_mean=float(np.mean(sim.p.nnb[:n])),
                 ns_per_particle_step=1e9 * float(np.median(o["times"])) if o["times"] else None)
        o["ns_per_pair"] = (o["ns_per_particle_step"] / o["neighbours_mean"]
                            if o["ns_per_particle_step"] and o["neighbours_mean"] else None)
        o["times"] = [1e9 * x for x in o["times"]]
    result = {"state": "the Sedov scene's lattice, random velocities", "n_side": n_side, "n": n_side**3,
              "dt": BENCH_DT / n_side, "rounds": rounds, "steps": steps, "min_round_s": min_round_s,
              "numba_threads": _numba_threads(), "host": socket.gethostname(), "code_version": code_version(),
              "load_average": list(os.getloadavg()), "choices": out}
    if out_json is not None:
        _write_json(Path(out_json), result)
    return result


# --- the LMCB case from the results database --------------------------------------------------------------
def lmcb_case_ids(choice: Choice, gammas) -> list[str]:
    """The grid's inviscid case ids (SPEC §10) that run this choice in the binary, one per gamma."""
    return [case_of_choice(choice.id, str(g)) for g in gammas]


def collect(study: dict, profile: str, run_files, bench_file, db_url: str | None, out_dir) -> dict:
    """Read the jobs' JSONs and the benchmark, query the database, write the study's outputs.

    Writes ``table.csv`` (one row per choice x problem), ``runs.csv`` (one row per job),
    ``table.md``, ``pareto.png`` and ``verdict.md`` in ``out_dir``, each atomically.
    Returns ``{"word": ..., "verdict": ..., "rows": ...}``.
    """
    import pandas as pd

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    runs = []
    for f in run_files:
        r = _read_json(Path(f))
        if r is None:
            raise StudyError(f"{f}: not a readable job result (rerun its job)")
        runs.append(r)
    if not runs:
        raise StudyError("collect: no job results given")
    bench = _read_json(Path(bench_file)) if bench_file else None
    bench = bench or {"choices": {}}
    claim = study["claim"]
    choices = [study["choices"][cid] for cid in dict.fromkeys(r["choice"] for r in runs)]
    lmcb_cfg = study.get("lmcb") or {}
    profiles = [profile if p == "current" else p for p in lmcb_cfg.get("profiles", ["quick", "current"])]
    profiles = list(dict.fromkeys(profiles))
    gammas = lmcb_cfg.get("gammas", ["1.1"])
    cases = {c.id: lmcb_case_ids(c, gammas) for c in choices}
    cases["werf"] = [claim["lmcb_werf"]]
    cases.update({c: [c] for c in claim["lmcb_compact"]})
    lmcb, lmcb_problem = lmcb_runs(db_url, cases, profiles)
    a1 = table_a1_summary(study, list(dict.fromkeys(c.kernel for c in choices)))
    rows = table_rows(study, runs, bench, lmcb, a1, skipped_jobs(study, profile))
    word, verdict = verdict_paragraph(bench, claim, sedov_pairs(runs, claim), lmcb, lmcb_problem)
    flat = [{**{k: v for k, v in r.items() if k not in ("errors", "health")},
             **{f"error_{k}": v for k, v in (r.get("errors") or {}).items()}} for r in runs]
    _write_text(out_dir / "table.csv", pd.DataFrame(rows).to_csv(index=False))
    runs_frame = pd.DataFrame(flat).sort_values(["problem", "choice", "resolution"])
    _write_text(out_dir / "runs.csv", runs_frame.to_csv(index=False))
    _write_text(out_dir / "table.md", markdown(study, profile, rows, bench, a1, verdict, lmcb_problem))
    _write_text(out_dir / "verdict.md", f"# Werf / compact cost ({profile} profile)\n\n{verdict}\n\n"
                + verdict_numbers(bench, claim) + "\n")
    plot_pareto(study, runs, out_dir / "pareto.png")
    return {"word": word, "verdict": verdict, "rows": rows}


# --- files -----------------------------------------------------------------------------------------------
_write_text = write_text_atomic



def _clean(obj):
    """NaN and infinities as null (strict JSON)."""
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    return obj


def _write_json(path: Path, obj) -> None:
    _write_text(path, json.dumps(_clean(json.loads(json.dumps(obj, default=jsonable))), indent=2) + "\n")


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None
