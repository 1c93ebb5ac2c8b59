"""What accuracy costs in time (SPEC §9): kernels, adaptivity, dissipation and refinements on
problems with known answers, beside their cost.

The study is declared in ``experiments/accuracy_cost.yaml`` (choices, problems, resolution
profiles) and run by ``snakemake accuracy_cost`` (``workflow/rules/accuracy_cost.smk``):

* :func:`run_job` — one (choice, problem, resolution): the problem's scene with the choice's
  physics, run after an in-process warm-up (so that the timed loop excludes numba's compilation
  and cache loading), compared with its exact solution; writes a small JSON.
* :func:`cost_bench` — every choice stepped on one 3D periodic lattice at equal particle number,
  interleaved round-robin in one process (median of the rounds), so that the load of this
  shared machine hits all choices alike: the cost ratios the verdict rests on.
* :func:`collect` — the table (CSV + Markdown), the cost-accuracy plot with its Pareto front,
  and the verdict on the paper's claim that Werf costs 4-5x the compact kernels (§3.2, §5.1).

Accuracy measures (each at three resolutions; convergence order = least-squares slope of
log error against log resolution, :func:`convergence_order`):

* Table A.1 (App. A.2): E = 1 - sum_j W(|x_j|) dx over the kernel's support, dx/h as in the
  study file (:func:`lmcb.analysis.kernel_products.summation_error`).
* Sod (1D): L1 of rho, v, p against the exact Riemann solution on |x| < 0.5
  (:func:`lmcb.analysis.verification.sod_errors`).
* Sedov-Taylor (3D): |R_shock / R_exact - 1| and |rho_peak / rho_peak_exact - 1| with
  rho_peak_exact = (gamma + 1)/(gamma - 1) rho (:func:`lmcb.analysis.verification.sedov_shock`).
* Keplerian ring (2D): L1(Sigma) / M against Lynden-Bell & Pringle at tau = tau0 + 12 nu t / R0^2
  (:func:`ring_l1`, the measure of ``tests/test_ring.py``).

Cost measures: loop wall time (``wall_s - compile_s`` of the run record, after the warm-up),
wall time per particle-step, mean neighbours per particle (the snapshot's ``NeighbourCount``),
the benchmark's time per particle-step and per pair, and the LMCB case's time to t_end from the
results database (``lmcb.analysis.db``), when it has been run.

A resolution is particles per unit length throughout: ``n_per_length`` (Sod), ``n_side`` of the
unit box (Sedov), 1 / spacing (ring), h / dx (Table A.1).
"""
from __future__ import annotations

import argparse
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

from lmcb.engine.atomic import jsonable, write_text_atomic

log = logging.getLogger("lmcb.accuracy_cost")

ROOT = Path(__file__).resolve().parent.parent
STUDY_FILE = ROOT / "experiments" / "accuracy_cost.yaml"
PROBLEMS = ("sod", "sedov", "ring")
#: Steps of the untimed warm-up run before the timed one (loads every compiled function).
WARMUP_STEPS = 2
#: Table A.1 entries below this are float64 round-off (W3's exact E is 0): no order is fitted.
A1_ROUNDOFF = 1e-13
#: Short labels of the kernels (the paper's names, SPEC §2).
KERNEL_LABELS = {"cubic": "W3", "wendland_c2": "W1", "fulk_quinn": "W2", "gauss": "WG", "erf": "Werf"}
ADAPTIVE_IDS = {"constant": "const", "asph": "asph"}


class StudyError(ValueError):
    """The study file is inconsistent, or a request names something it does not define."""


# --- the study file ------------------------------------------------------------------------------
@dataclass(frozen=True)
class Choice:
    """One point of kernel x adaptivity x dissipation x refine (SPEC §2, §4-5)."""

    id: str
    kernel: str
    adaptive: str
    dissipation: str
    refine: bool
    problems: tuple


def choice_id(kernel: str, adaptive: str, dissipation: str, refine: bool = False) -> str:
    """``{kernel}-{const|asph}-{dissipation}[-refine]``: the SPEC §10 case-id fragment."""
    return f"{kernel}-{ADAPTIVE_IDS[adaptive]}-{dissipation}" + ("-refine" if refine else "")


def load_study(path=STUDY_FILE) -> dict:
    """Read and check the study file; returns a dict with ``choices`` as :class:`Choice` objects.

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
        if c.get("adaptive", "constant") not in ADAPTIVE_IDS:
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


def format_resolution(r) -> str:
    """A resolution as file names spell it (``200``, ``33``)."""
    return f"{float(r):g}"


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
    out = [("name", f"ac-{choice.id}-{problem}-{format_resolution(res)}")]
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


# --- accuracy of one run ---------------------------------------------------------------------------
#: Width of the radial smoothing of Sigma, in initial ring spacings (:func:`ring_l1`).
RING_SMOOTHING = 2.0


def _gauss(x, w):
    return np.exp(-0.5 * (x / w) ** 2) / (math.sqrt(2.0 * math.pi) * w)


def ring_l1(path, r_lo: float = 0.3, r_hi: float = 1.9, n_grid: int = 161) -> dict:
    """L1(Sigma) / M of a ring snapshot against Lynden-Bell & Pringle (Pringle 1981, Eq. 2.13).

    The particles sit on rings (spacing d) that drift radially, so a histogram of R aliases: a bin
    holds a varying number of rings and Sigma jumps by tens of per cent from bin to bin (measured:
    L1 = 0.35 at d = 1/71 beside 0.13 at 1/50 and 1/100, with the same second moment). Both sides
    are therefore smoothed in R by the same Gaussian of width ``RING_SMOOTHING`` d:
    Sigma_w(R) = sum_j m_j g(R - R_j) / (2 pi R) and the exact 2 pi R Sigma convolved with g, on a
    grid of [r_lo, r_hi] R0; L1 = sum |Sigma_w - Sigma_exact,w| / sum Sigma_exact,w. The start
    (tau0) then agrees to ~1e-3. tau = tau0 + 12 nu t / R0^2, nu = ``physics.viscosity.nu_shear``.
    """
    import yaml

    from lmcb.analysis.exact.lbp import surface_density
    from lmcb.engine.snapshots import read_snapshot

    snap = read_snapshot(path)
    scene = yaml.safe_load(snap["config_yaml"])
    ic = scene["initial_conditions"]
    nu = scene["physics"]["viscosity"]["nu_shear"]
    r0 = ic["r0"]
    t = snap["header"]["Time"]
    tau = ic["tau0"] + 12.0 * nu * t / r0**2
    w = RING_SMOOTHING * float(ic["spacing"])
    f = snap["fields"]
    r = np.hypot(f["Coordinates"][:, 0], f["Coordinates"][:, 1])
    grid = np.linspace(r_lo * r0, r_hi * r0, n_grid)
    sigma = np.array([np.sum(f["Masses"] * _gauss(rc - r, w)) for rc in grid]) / (2 * np.pi * grid)
    fine = np.arange(max(1e-6, r_lo * r0 - 6 * w), r_hi * r0 + 6 * w, w / 10.0)
    ring = 2 * np.pi * fine * surface_density(fine, tau, ic["ring_mass"], r0) * (w / 10.0)
    exact = np.array([np.sum(ring * _gauss(rc - fine, w)) for rc in grid]) / (2 * np.pi * grid)
    return {"time": t, "tau": tau, "L1_sigma": float(np.sum(np.abs(sigma - exact)) / np.sum(exact))}


def problem_errors(problem: str, path, resolution=None) -> dict:
    """The problem's error measures (the study's ``metrics``) of a final snapshot."""
    from lmcb.analysis.verification import sedov_shock, sod_errors

    if problem == "sod":
        e = sod_errors(path)
        return {k: e[k] for k in ("L1_rho", "L1_v", "L1_p")}
    if problem == "sedov":
        # Bins of half a lattice spacing (the verification's 50 bins are 0.3 spacing at 32^3).
        nbins = max(10, int(round(float(resolution)))) if resolution else 50
        s = sedov_shock(path, nbins=nbins)
        # The fits use |error|; the signed values (runs.csv) show where one crosses zero, which
        # makes a local order meaningless.
        return {"shock_radius": abs(s["r_shock"] / s["r_exact"] - 1.0),
                "density_peak": abs(s["rho_peak"] / s["rho_peak_exact"] - 1.0),
                "shock_radius_signed": s["r_shock"] / s["r_exact"] - 1.0,
                "density_peak_signed": s["rho_peak"] / s["rho_peak_exact"] - 1.0,
                "r_shock": s["r_shock"], "r_exact": s["r_exact"], "rho_peak": s["rho_peak"],
                "rho_peak_exact": s["rho_peak_exact"]}
    if problem == "ring":
        return {"L1_sigma": ring_l1(path)["L1_sigma"]}
    raise StudyError(f"unknown problem {problem!r} (known: {', '.join(PROBLEMS)})")


def _neighbours(path) -> dict:
    from lmcb.engine.snapshots import read_snapshot

    snap = read_snapshot(path)
    nn = np.asarray(snap["fields"]["NeighbourCount"], dtype=float)
    return {"n_particles": int(nn.size), "neighbours_mean": float(nn.mean()) if nn.size else None,
            "neighbours_median": float(np.median(nn)) if nn.size else None, "snapshot_time": snap["header"]["Time"]}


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
        Run(scene, warm, stop_after_steps=WARMUP_STEPS).execute()
    except Exception as exc:  # the timed run below meets it again and records it
        log.warning("%s: warm-up raised %s", run_dir.name, exc)
    shutil.rmtree(warm, ignore_errors=True)
    t0 = time.perf_counter()
    try:
        record = Run(scene, run_dir).execute()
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
        result.update(_neighbours(snaps[-1]))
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
    overrides += [("name", f"bench-{choice.id}"), (prob["resolution_key"], int(n_side))]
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


# --- Table A.1 ----------------------------------------------------------------------------------------
def table_a1_errors(kernel: str, spacings) -> dict:
    """E(dx/h) of Table A.1 over the kernel's whole support (Werf: 4h), keyed by dx/h."""
    from lmcb.analysis.kernel_products import summation_error
    from lmcb.engine.kernels import get_kernel

    window = float(get_kernel(kernel).support)
    return {float(dx): summation_error(kernel, float(dx), window) for dx in spacings}


# --- fits and fronts -----------------------------------------------------------------------------------
def convergence_order(resolutions, errors, floor: float = 0.0) -> float:
    """Order p of error ~ resolution^-p: minus the least-squares slope of log error on log resolution.

    Errors that are not finite or not above ``floor`` (a failed run, an exact zero, round-off)
    are left out; with fewer than two points left the order is NaN.
    """
    r = np.asarray(resolutions, dtype=float)
    e = np.abs(np.asarray([np.nan if x is None else x for x in errors], dtype=float))
    ok = np.isfinite(r) & (r > 0) & np.isfinite(e) & (e > floor)
    if ok.sum() < 2 or np.ptp(r[ok]) == 0:
        return math.nan
    slope = np.polyfit(np.log(r[ok]), np.log(e[ok]), 1)[0]
    return float(-slope)


def pareto_front(costs, errors) -> np.ndarray:
    """Mask of the points no other point beats in both cost and error (smaller is better in both).

    A point is dominated when another costs no more and errs no more, and is strictly better in
    one. Points with a non-finite cost or error are never on the front.
    """
    c = np.asarray([np.nan if x is None else x for x in costs], dtype=float)
    e = np.asarray([np.nan if x is None else x for x in errors], dtype=float)
    valid = np.isfinite(c) & np.isfinite(e)
    front = valid.copy()
    for i in np.flatnonzero(valid):
        others = valid & (c <= c[i]) & (e <= e[i]) & ((c < c[i]) | (e < e[i]))
        front[i] = not others.any()
    return front


# --- the LMCB case from the results database --------------------------------------------------------------
def lmcb_case_ids(choice: Choice, gammas) -> list[str]:
    """The grid's inviscid case ids (SPEC §10) that run this choice in the binary, one per gamma."""
    return [f"{choice.id}-g{g}-inviscid" for g in gammas]


def _run_summary(run: dict) -> dict:
    from lmcb.analysis.db import loop_cost

    loop, steps = loop_cost(run)
    return {"case_id": run.get("case_id"), "profile": run.get("profile"), "status": run.get("status"),
            "wall_s": run.get("wall_s"), "loop_s": loop, "t_end": run.get("t_end"), "t_reached": run.get("t_reached"),
            "n_final": run.get("n_final"), "particle_steps": steps, "steps": run.get("steps"),
            "s_per_particle_step": loop / steps if steps else None, "code_version": run.get("code_version")}


def lmcb_runs(db_url: str | None, case_lists: dict, profiles) -> tuple[dict, str | None]:
    """For each key, the latest run of the first of its case ids found in the first profile that has one.

    Returns ``({key: summary or None}, problem)``; ``problem`` says why nothing could be read
    (no database, unreadable) and is None otherwise. Reading never creates a database.
    """
    from lmcb.analysis.db import DatabaseError, connect

    found = {key: None for key in case_lists}
    try:
        db = connect(db_url or None, create=False)
    except Exception as exc:  # a missing file, an unreachable server: the column says so
        return found, f"no results database ({exc.__class__.__name__}: {exc})"
    try:
        for key, cases in case_lists.items():
            for profile in profiles:
                hit = next((r for r in (db.latest_run(c, profile) for c in cases) if r is not None), None)
                if hit is not None:
                    found[key] = _run_summary(hit)
                    break
    except DatabaseError as exc:
        return found, f"results database unreadable ({exc})"
    finally:
        db.close()
    return found, None


# --- the verdict -------------------------------------------------------------------------------------------
def claim_band(claim: dict) -> tuple[float, float]:
    """The paper's ratio range widened by the timing scatter: (lo (1 - s), hi (1 + s))."""
    lo, hi = claim["ratio"]
    s = float(claim.get("scatter", 0.0))
    return lo * (1.0 - s), hi * (1.0 + s)


def _ratio(a, b):
    return a / b if a and b and math.isfinite(a) and math.isfinite(b) else None


def werf_ratios(bench: dict, claim: dict) -> dict:
    """Werf / compact ratios of the benchmark: per particle-step, per pair, and of neighbours."""
    ch = bench.get("choices", {})
    w = ch.get(claim["werf"]) or {}
    out = {}
    for cid in claim["compact"]:
        c = ch.get(cid) or {}
        out[cid] = {"per_particle_step": _ratio(w.get("ns_per_particle_step"), c.get("ns_per_particle_step")),
                    "per_pair": _ratio(w.get("ns_per_pair"), c.get("ns_per_pair")),
                    "neighbours": _ratio(w.get("neighbours_mean"), c.get("neighbours_mean")),
                    "werf_ns": w.get("ns_per_particle_step"), "compact_ns": c.get("ns_per_particle_step"),
                    "werf_neighbours": w.get("neighbours_mean"), "compact_neighbours": c.get("neighbours_mean"),
                    "werf_status": w.get("status", "not run"), "compact_status": c.get("status", "not run"),
                    "werf_error": w.get("error"), "compact_error": c.get("error")}
    return out


def verdict_word(ratios, band) -> str:
    """``confirmed`` when every ratio lies in the band, ``not confirmed`` when one does not,
    ``cannot be judged`` without any ratio."""
    values = [r for r in ratios if r is not None and math.isfinite(r)]
    if not values:
        return "cannot be judged"
    lo, hi = band
    return "confirmed" if all(lo <= r <= hi for r in values) else "not confirmed"


def _kernel_name(cid: str) -> str:
    return KERNEL_LABELS.get(cid.split("-")[0], cid)


def verdict_paragraph(bench: dict, claim: dict, sedov_pairs: dict | None = None, lmcb: dict | None = None,
                      lmcb_problem: str | None = None) -> tuple[str, str]:
    """The verdict on "Werf costs 4-5x the compact kernels at equal particle numbers" (paper §3.2, §5.1).

    The verdict rests on the interleaved benchmark (same particles, same process, same load):
    Werf's wall time per particle-step over each compact kernel's (:func:`verdict_word`). It is
    split exactly into the neighbour ratio times the per-pair ratio, which says where the cost
    comes from. ``sedov_pairs`` (the full Sedov runs at their largest common resolution:
    ``{compact_id: {"werf": job, "compact": job}}``) and ``lmcb`` (the binary's runs from the
    results database: ``{"werf": summary, compact_case: summary}``) are reported beside it.
    Returns ``(word, paragraph)``, word ``confirmed``, ``not confirmed`` or ``cannot be judged``.
    """
    band = claim_band(claim)
    lo, hi = claim["ratio"]
    ratios = werf_ratios(bench, claim)
    word = verdict_word([r["per_particle_step"] for r in ratios.values()], band)
    threads = bench.get("numba_threads")
    parts = [f"**Verdict: {word}.** The paper finds Werf runs \"at least ~{lo:g}-{hi:g} times longer\" than "
             f"compact-kernel runs at comparable particle numbers (§3.2, §5.1); judged here on wall time per "
             f"particle-step, Werf / compact, against {band[0]:.3g}-{band[1]:.3g} ({lo:g}-{hi:g} widened by the "
             f"{100 * claim.get('scatter', 0):.0f} % timing scatter of this machine)."]
    bits, sides = [], []
    for cid, r in ratios.items():
        name = _kernel_name(cid)
        x = r["per_particle_step"]
        if x is None:
            failed = [f"{c} {st}" + (f" ({_short(e, 120)})" if e else "") for c, st, e in
                      ((claim["werf"], r["werf_status"], r["werf_error"]), (cid, r["compact_status"], r["compact_error"]))
                      if st != "ok"]
            bits.append(f"against {name} there is no ratio ({'; '.join(failed) or 'no timing'})")
            continue
        side = "inside" if band[0] <= x <= band[1] else "above" if x > band[1] else "below"
        sides.append((name, side))
        bits.append(f"Werf costs {x:.2f}x {name} ({r['werf_ns']:.0f} vs {r['compact_ns']:.0f} ns per particle-step, "
                    f"{side} the band) = {r['neighbours']:.2f}x the neighbours ({r['werf_neighbours']:.0f} vs "
                    f"{r['compact_neighbours']:.0f}) x {r['per_pair']:.2f}x the cost per pair")
    parts.append(f"In the interleaved benchmark (3D periodic lattice with random velocities, {bench.get('n')} "
                 f"particles for every kernel, "
                 f"Werf with W3's h, W3 and W1 with equal supports; median of {bench.get('rounds')} rounds, "
                 f"{threads} numba thread{'s' if threads != 1 else ''}): " + "; ".join(bits) + ".")
    if word == "not confirmed":
        off = [f"{n} ({side})" for n, side in sides if side != "inside"]
        parts.append("Outside the band: " + ", ".join(off) + "; with W3's h, Werf's 4h support holds (4/2)^3 = 8x "
                     "W3's neighbours in 3D, so the ratio is set by the neighbour count unless a Werf pair is "
                     "much cheaper than a compact one.")
    runs = []
    for cid, pair in (sedov_pairs or {}).items():
        w, c = pair.get("werf") or {}, pair.get("compact") or {}
        name = _kernel_name(cid)
        if w.get("status") != "completed" or c.get("status") != "completed":
            runs.append(f"vs {name} no ratio (Werf {w.get('status')}, {name} {c.get('status')})")
            continue
        per = _ratio(w.get("s_per_particle_step"), c.get("s_per_particle_step"))
        tot = _ratio(w.get("loop_s"), c.get("loop_s"))
        st = _ratio(w.get("steps"), c.get("steps"))
        runs.append(f"vs {name} at {format_resolution(w['resolution'])}^3 particles {_fmt(per, '.2f')}x per "
                    f"particle-step and {_fmt(tot, '.2f')}x in time to t_end ({_fmt(st, '.2f')}x the steps)")
    if runs:
        parts.append("The full Sedov runs (separate jobs, so their timings carry the machine's load): Werf "
                     + "; ".join(runs) + ".")
    if lmcb_problem:
        parts.append(f"LMCB runs: not read ({lmcb_problem}).")
    elif lmcb is not None:
        w = lmcb.get("werf")
        if w is None:
            parts.append(f"LMCB runs: {claim['lmcb_werf']} not run (no run in the results database).")
        else:
            texts = []
            for case in claim["lmcb_compact"]:
                c = lmcb.get(case)
                if c is None:
                    texts.append(f"{case} not run")
                    continue
                per = _ratio(w["s_per_particle_step"], c["s_per_particle_step"])
                tot = _ratio(w["wall_s"], c["wall_s"])
                few = min(w["particle_steps"], c["particle_steps"]) < 1_000_000
                texts.append(f"vs {case} ({c['profile']}, {c['status']}, N = {c['n_final']}): "
                             f"{_fmt(per, '.2f')}x per particle-step, {_fmt(tot, '.2f')}x in time to t_end"
                             + (" (under 1e6 particle-steps: timed mostly by the interpreter, not judged)" if few else ""))
            parts.append(f"LMCB runs from the results database: {claim['lmcb_werf']} ({w['profile']}, {w['status']}, "
                         f"N = {w['n_final']}) " + "; ".join(texts) + ".")
    return word, " ".join(parts)


# --- collecting the study ----------------------------------------------------------------------------------
def _metric_names(study: dict, problem: str) -> list[str]:
    return list(study["problems"][problem]["metrics"])


def table_rows(study: dict, runs: list[dict], bench: dict, lmcb: dict, a1: dict, skipped=()) -> list[dict]:
    """One row per (choice, problem): errors at the finest completed resolution, their orders, and the costs.

    ``skipped``: the (choice, problem, resolution label) the profile leaves out, noted in the row.
    """
    rows = []
    by_key: dict = {}
    for r in runs:
        by_key.setdefault((r["choice"], r["problem"]), []).append(r)
    for (cid, problem), rs in by_key.items():
        choice = study["choices"][cid]
        rs = sorted(rs, key=lambda r: r["resolution"])
        ok = [r for r in rs if r["status"] == "completed"]
        bad = [r for r in rs if r["status"] != "completed"]
        status = "ok" if not bad else "; ".join(
            f"{r['status']} at {format_resolution(r['resolution'])}: {_short(r.get('error'))}" for r in bad)
        skips = sorted((float(res) for c, p, res in skipped if (c, p) == (cid, problem)))
        if skips:
            status += f"; {' '.join(format_resolution(x) for x in skips)} skipped (too long for the profile)"
        row = {"choice": cid, "kernel": choice.kernel, "adaptive": choice.adaptive, "dissipation": choice.dissipation,
               "refine": choice.refine, "problem": problem,
               "resolutions": " ".join(format_resolution(r["resolution"]) for r in rs),
               "completed": f"{len(ok)}/{len(rs)}" + (f" (+{len(skips)} skipped)" if skips else ""), "status": status}
        finest = ok[-1] if ok else None
        for m in _metric_names(study, problem):
            row[m] = finest["errors"].get(m) if finest else None
            row[f"{m}_order"] = convergence_order([r["resolution"] for r in ok], [r["errors"].get(m) for r in ok])
        last = finest or (rs[-1] if rs else None)
        row.update({"finest_resolution": last["resolution"] if last else None,
                    "n_particles": last.get("n_particles") if last else None,
                    "loop_s": last.get("loop_s") if last else None,
                    "us_per_particle_step": (1e6 * last["s_per_particle_step"]
                                             if last and last.get("s_per_particle_step") else None),
                    "neighbours": last.get("neighbours_mean") if last else None})
        b = (bench.get("choices") or {}).get(cid) or {}
        row.update({"bench_ns_per_particle_step": b.get("ns_per_particle_step"),
                    "bench_neighbours": b.get("neighbours_mean"),
                    "bench_ns_per_pair": b.get("ns_per_pair"), "bench_status": b.get("status", "not run")})
        e = a1.get(choice.kernel, {})
        row.update({"tableA1_E": e.get("E_finest"), "tableA1_order": e.get("order")})
        l = lmcb.get(cid)
        row.update({"lmcb_case": l["case_id"] if l else "not run", "lmcb_profile": l["profile"] if l else None,
                    "lmcb_status": l["status"] if l else None, "lmcb_wall_s": l["wall_s"] if l else None,
                    "lmcb_t_end": l["t_end"] if l else None, "lmcb_n_final": l["n_final"] if l else None,
                    "lmcb_us_per_particle_step": 1e6 * l["s_per_particle_step"] if l and l["s_per_particle_step"] else None})
        rows.append(row)
    order = {cid: i for i, cid in enumerate(study["choices"])}
    rows.sort(key=lambda r: (PROBLEMS.index(r["problem"]), order[r["choice"]]))
    return rows


def table_a1_summary(study: dict, kernels) -> dict:
    """Table A.1 errors of each kernel at the study's spacings, the finest one and the order in h/dx."""
    spacings = [float(x) for x in study["table_a1_spacings"]]
    out = {}
    for k in kernels:
        e = table_a1_errors(k, spacings)
        finest = min(spacings)
        out[k] = {"E": e, "E_finest": e[finest], "dx_finest": finest,
                  "order": convergence_order([1.0 / dx for dx in spacings], [e[dx] for dx in spacings], A1_ROUNDOFF)}
    return out


def _short(msg, n: int = 90) -> str:
    msg = (msg or "").replace("\n", " ").replace("|", "/")
    return msg if len(msg) <= n else msg[: n - 1] + "…"


def _fmt(x, spec: str = ".3g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return format(x, spec)


def markdown(study: dict, profile: str, rows: list[dict], bench: dict, a1: dict, verdict: str,
             lmcb_problem: str | None) -> str:
    """The Markdown table: accuracy per problem, then cost per choice, Table A.1, and the verdict."""
    lines = [f"# Accuracy and cost ({profile} profile)", "",
             f"Study file `{Path(study['path']).name}`; generated by `analysis/accuracy_cost.py` "
             "(docs/accuracy_cost.md). Errors at the finest completed resolution; order = least-squares slope of "
             "log error vs log resolution (particles per unit length) over the completed resolutions. Cost at the "
             "finest resolution: loop wall time (compilation excluded), per particle-step, mean neighbours. "
             "Timings of separate jobs scatter with the machine's load; the benchmark below is interleaved.", ""]
    titles = {"sod": "Sod shock tube (1D, gamma = 1.4, t = 0.2, L1 on |x| < 0.5)",
              "sedov": "Sedov-Taylor blast (3D, gamma = 5/3): |R/R_exact - 1|, |rho_peak/rho_peak_exact - 1|",
              "ring": "Viscous Keplerian ring (2D, constant nu of the ring scene): L1(Sigma)/M against Lynden-Bell & Pringle"}
    for problem in PROBLEMS:
        prow = [r for r in rows if r["problem"] == problem]
        if not prow:
            continue
        metrics = _metric_names(study, problem)
        head = ["choice", "runs", *[f"{m} (order)" for m in metrics], "N", "loop s", "µs / particle-step",
                "neighbours", "status"]
        lines += [f"## {titles[problem]}", "", f"Resolutions: {prow[0]['resolutions']}.", "",
                  "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in prow:
            cells = [r["choice"], r["completed"], *[f"{_fmt(r[m])} ({_fmt(r[m + '_order'], '.2f')})" for m in metrics],
                     _fmt(r["n_particles"], "d") if r["n_particles"] else "–", _fmt(r["loop_s"], ".3g"),
                     _fmt(r["us_per_particle_step"], ".3g"), _fmt(r["neighbours"], ".1f"), _short(r["status"], 120)]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["## Cost per choice", "",
              f"Benchmark: 3D periodic lattice (the Sedov scene's) with random velocities, {bench.get('n')} particles, "
              "every choice stepped in turn in one process "
              f"(median of {bench.get('rounds')} rounds x {bench.get('steps')} steps, {bench.get('numba_threads')} "
              f"thread(s), load average {', '.join(f'{x:.1f}' for x in bench.get('load_average', []))}). "
              "LMCB: the choice's binary case from the results database"
              + (f" ({lmcb_problem})" if lmcb_problem else "") + ".", "",
              "| choice | ns / particle-step | neighbours | ns / pair | x W3 | Table A.1 E (order) | LMCB case | "
              "LMCB time to t_end | LMCB µs / particle-step |", "|---|---|---|---|---|---|---|---|---|"]
    ch = bench.get("choices") or {}
    base = (ch.get("cubic-const-av") or {}).get("ns_per_particle_step")
    seen = set()
    for r in rows:
        if r["choice"] in seen:
            continue
        seen.add(r["choice"])
        b = ch.get(r["choice"]) or {}
        cost = b.get("ns_per_particle_step")
        bench_cell = (_fmt(cost, ".0f") if b.get("status") == "ok"
                      else f"{b.get('status', 'not run')}: {_short(b.get('error'), 60)}")
        if r["lmcb_case"] == "not run":
            lm = ["not run", "–", "–"]
        else:
            t = (f"{r['lmcb_wall_s']:.1f} s to t = {r['lmcb_t_end']:g} ({r['lmcb_profile']}, {r['lmcb_status']}, "
                 f"N = {r['lmcb_n_final']})")
            lm = [r["lmcb_case"], t, _fmt(r["lmcb_us_per_particle_step"], ".3g")]
        lines.append("| " + " | ".join([r["choice"], bench_cell, _fmt(b.get("neighbours_mean"), ".1f"),
                                         _fmt(b.get("ns_per_pair"), ".1f"), _fmt(_ratio(cost, base), ".2f"),
                                         f"{_fmt(r['tableA1_E'], '.3g')} ({_fmt(r['tableA1_order'], '.2f')})", *lm]) + " |")
    spacings = [float(x) for x in study["table_a1_spacings"]]
    lines += ["", "## Table A.1 error of each kernel (1D, over its support)", "",
              "| kernel | " + " | ".join(f"dx/h = {dx:g}" for dx in spacings) + " | order in h/dx |",
              "|---|" + "---|" * (len(spacings) + 1)]
    for k, e in a1.items():
        if math.isfinite(e["order"]):
            order = f"{e['order']:.2f}"
        else:
            order = "none: E is round-off (exactly 0)" if all(abs(v) < A1_ROUNDOFF for v in e["E"].values()) else "–"
        lines.append(f"| {KERNEL_LABELS.get(k, k)} ({k}) | " + " | ".join(_fmt(e['E'][dx], '.3e') for dx in spacings)
                     + f" | {order} |")
    lines += ["", "## The Werf / compact cost claim", "", verdict, ""]
    return "\n".join(lines)


def plot_pareto(study: dict, runs: list[dict], path) -> None:
    """Error against loop wall time to t_end, one panel per problem (its first metric), every
    (choice, resolution) a point, each choice's resolutions joined, the Pareto front marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problems = [p for p in PROBLEMS if any(r["problem"] == p for r in runs)]
    fig, axes = plt.subplots(1, max(len(problems), 1), figsize=(5.2 * max(len(problems), 1), 4.6), squeeze=False)
    cmap = plt.get_cmap("tab20")  # the dark shades first, then the light ones
    colours = {cid: cmap((2 * i) % 20 + (2 * i // 20) % 2) for i, cid in enumerate(study["choices"])}
    for ax, problem in zip(axes[0], problems):
        metric = _metric_names(study, problem)[0]
        pts = [r for r in runs if r["problem"] == problem and r["status"] == "completed"
               and r["errors"].get(metric) is not None and (r.get("loop_s") or 0) > 0]
        for cid in dict.fromkeys(r["choice"] for r in pts):
            rs = sorted((r for r in pts if r["choice"] == cid), key=lambda r: r["resolution"])
            ax.plot([r["loop_s"] for r in rs], [r["errors"][metric] for r in rs], "o-", ms=4, lw=1,
                    color=colours[cid], label=cid)
        costs = [r["loop_s"] for r in pts]
        errs = [r["errors"][metric] for r in pts]
        mask = pareto_front(costs, errs)
        front = sorted((c, e) for c, e, m in zip(costs, errs, mask) if m)
        if front:
            ax.step([c for c, _ in front], [e for _, e in front], "k--", where="post", lw=1, label="Pareto front")
            ax.plot([c for c, _ in front], [e for _, e in front], "o", ms=9, mfc="none", mec="k")
        failed = sorted({r["choice"] for r in runs if r["problem"] == problem and r["status"] != "completed"})
        if failed:
            ax.text(0.02, 0.02, "not completed: " + ", ".join(failed), transform=ax.transAxes, fontsize=6, va="bottom")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("loop wall time to t_end [s]")
        ax.set_ylabel(metric)
        ax.set_title(problem)
        ax.legend(fontsize=6, loc="upper right")
    fig.suptitle("Accuracy against cost (three resolutions per choice; circled: the Pareto front)", fontsize=10)
    fig.tight_layout()
    _save_figure(fig, Path(path))


def _sedov_pairs(runs: list[dict], claim: dict) -> dict:
    """Werf's and each compact kernel's Sedov runs at their largest common resolution."""
    sedov = {(r["choice"], r["resolution"]): r for r in runs if r["problem"] == "sedov"}
    out = {}
    for cid in claim["compact"]:
        common = sorted({res for (c, res) in sedov if c == claim["werf"]} & {res for (c, res) in sedov if c == cid})
        if common:
            out[cid] = {"werf": sedov[(claim["werf"], common[-1])], "compact": sedov[(cid, common[-1])]}
    return out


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
    word, verdict = verdict_paragraph(bench, claim, _sedov_pairs(runs, claim), lmcb, lmcb_problem)
    flat = [{**{k: v for k, v in r.items() if k not in ("errors", "health")},
             **{f"error_{k}": v for k, v in (r.get("errors") or {}).items()}} for r in runs]
    _write_text(out_dir / "table.csv", pd.DataFrame(rows).to_csv(index=False))
    runs_frame = pd.DataFrame(flat).sort_values(["problem", "choice", "resolution"])
    _write_text(out_dir / "runs.csv", runs_frame.to_csv(index=False))
    _write_text(out_dir / "table.md", markdown(study, profile, rows, bench, a1, verdict, lmcb_problem))
    _write_text(out_dir / "verdict.md", f"# Werf / compact cost ({profile} profile)\n\n{verdict}\n\n"
                + _verdict_numbers(bench, claim) + "\n")
    plot_pareto(study, runs, out_dir / "pareto.png")
    return {"word": word, "verdict": verdict, "rows": rows}


def _verdict_numbers(bench: dict, claim: dict) -> str:
    lines = ["| compact | Werf / compact per particle-step | per pair | neighbours | status |", "|---|---|---|---|---|"]
    for cid, r in werf_ratios(bench, claim).items():
        lines.append(f"| {cid} | {_fmt(r['per_particle_step'], '.2f')} | {_fmt(r['per_pair'], '.2f')} | "
                     f"{_fmt(r['neighbours'], '.2f')} | Werf {r['werf_status']}, compact {r['compact_status']} |")
    lo, hi = claim_band(claim)
    return "\n".join(lines) + (f"\n\nBand: {lo:.3g}-{hi:.3g} (paper {claim['ratio'][0]:g}-{claim['ratio'][1]:g}, "
                               f"scatter {claim.get('scatter', 0):g}).")


# --- files -----------------------------------------------------------------------------------------------
_write_text = write_text_atomic
_jsonable = jsonable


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
    _write_text(path, json.dumps(_clean(json.loads(json.dumps(obj, default=_jsonable))), indent=2) + "\n")


def _read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _save_figure(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)
    plt.close(fig)


# --- command line ------------------------------------------------------------------------------------------
def _cmd_run(args) -> int:
    study = load_study(args.study)
    result = run_job(study, args.choice, args.problem, args.resolution, args.profile, args.out)
    print(f"{args.out}: {result['status']}" + (f" ({result['error']})" if result.get("error") else ""))
    return 0


def _cmd_bench(args) -> int:
    study = load_study(args.study)
    result = cost_bench(study, args.profile, args.out)
    for cid, r in result["choices"].items():
        print(f"{cid:32s} {r['status']:7s} {_fmt(r.get('ns_per_particle_step'), '.0f'):>8s} ns/particle-step "
              f"{_fmt(r.get('neighbours_mean'), '.1f'):>7s} neighbours" + (f"  {r['error']}" if r.get("error") else ""))
    return 0


def _cmd_collect(args) -> int:
    study = load_study(args.study)
    out = collect(study, args.profile, args.runs, args.bench, args.db_url, args.out)
    print(out["verdict"])
    return 0


def _cmd_jobs(args) -> int:
    study = load_study(args.study)
    for job in jobs(study, args.profile):
        print(" ".join(job))
    return 0


def _add_subcommands(sub) -> None:
    """The subcommands ``jobs``, ``run``, ``bench`` and ``collect`` on an ``add_subparsers()`` object."""
    study = argparse.ArgumentParser(add_help=False)
    study.add_argument("--study", default=str(STUDY_FILE), help="study file (default: experiments/accuracy_cost.yaml)")
    study.add_argument("--profile", default="quick", help="resolution profile of the study file (default: quick)")
    p = sub.add_parser("jobs", parents=[study], help="list the (choice, problem, resolution) jobs of a profile")
    p.set_defaults(func=_cmd_jobs)
    p = sub.add_parser("run", parents=[study], help="run one (choice, problem, resolution) and write its JSON")
    p.add_argument("--choice", required=True)
    p.add_argument("--problem", required=True, choices=PROBLEMS)
    p.add_argument("--resolution", required=True, type=float, help="particles per unit length")
    p.add_argument("--out", required=True, help="the job's JSON (its run directory is the same path without .json)")
    p.set_defaults(func=_cmd_run)
    p = sub.add_parser("bench", parents=[study], help="the interleaved cost benchmark of every choice")
    p.add_argument("--out", required=True, help="JSON file")
    p.set_defaults(func=_cmd_bench)
    p = sub.add_parser("collect", parents=[study], help="table, Pareto plot and verdict from the jobs' JSONs")
    p.add_argument("--runs", nargs="+", required=True, help="the jobs' JSON files")
    p.add_argument("--bench", default=None, help="the benchmark's JSON")
    p.add_argument("--db-url", default=None, help="results database URL (default: $LMCB_DB_URL or results/lmcb.sqlite)")
    p.add_argument("--out", required=True, help="output directory")
    p.set_defaults(func=_cmd_collect)


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``accuracy-cost`` (subcommands ``jobs``, ``run``, ``bench``, ``collect``) to the ``lmcb``
    ``add_subparsers()`` object; each subcommand sets ``func`` (``args.func(args)`` returns the exit
    status; a :class:`StudyError` is a refusal to print). Returns the command's parser."""
    cmd = subparsers.add_parser("accuracy-cost", help="the accuracy-cost study (SPEC §9): jobs, run, bench, collect",
                                description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    _add_subcommands(cmd.add_subparsers(dest="ac_command", required=True))
    return cmd


def main(argv=None) -> int:
    """``python -m lmcb.analysis.accuracy_cost {jobs,run,bench,collect} ...`` (= ``lmcb accuracy-cost ...``)."""
    import sys

    parser = argparse.ArgumentParser(prog="python -m lmcb.analysis.accuracy_cost", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    _add_subcommands(parser.add_subparsers(dest="ac_command", required=True))
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if args.verbose else logging.INFO,
                        format="%(asctime)s %(name)s %(levelname)s %(message)s", datefmt="%H:%M:%S")
    try:
        return args.func(args)
    except StudyError as exc:
        print(f"accuracy-cost: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
