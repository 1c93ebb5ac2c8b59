"""Run one scene to an output directory (SPEC §10): snapshots, rates.csv, record.json, checkpoint.

Layout of ``DIR``::

    scene.yaml            the resolved scene (what was run)
    snapshots/snap_NNNNN.h5
    rates.csv             time,n_domain,injected,accreted,lost (cumulative counts)
    record.json           status, timings, health counters
    checkpoint.h5         full state at the last snapshot; ``--resume`` continues from it

Every file is written atomically (temporary file + rename), so a killed run never leaves a
half-written file under a final name.
"""
from __future__ import annotations

import json
import logging
import os
import signal
import socket
import time
from pathlib import Path

import h5py
import numpy as np

from engine import scene as scene_mod
from engine.health import HealthError
from engine.ics import make_initial_conditions
from engine.particles import Particles
from engine.provenance import code_version
from engine.scheme import Physics
from engine.simulation import Simulation
from engine.snapshots import snapshot_path, write_snapshot
from engine.units import CODE_UNITS

log = logging.getLogger("lmcb.run")
CHECKPOINT = "checkpoint.h5"


class Interrupted(RuntimeError):
    """SIGINT or SIGTERM arrived; the run stops at the end of the current step."""


def physics_from_scene(scene: dict) -> Physics:
    """The engine's ``Physics`` of a resolved scene."""
    ph = scene["physics"]
    b = scene["boundaries"]
    t = scene["time"]
    dim = scene["dimension"]
    lo = (list(b["box_lo"]) + [0.0, 0.0, 0.0])[:3]
    hi = (list(b["box_hi"]) + [1.0, 1.0, 1.0])[:3]
    return Physics(dim=dim, kernel=ph["kernel"], adaptive=ph["adaptive"],
                   density=None if ph["density"] == "auto" else ph["density"], dissipation=ph["dissipation"],
                   gamma=ph["gamma"], mu=ph["mu"], alpha=ph["av"]["alpha"], beta=ph["av"]["beta"],
                   xi_frac=ph["av"]["xi_frac"], q_min=ph["q_min"], c_cfl=t["c_cfl"], c_force=t["c_force"],
                   periodic=b["periodic"], box_lo=tuple(lo), box_hi=tuple(hi), curl=ph["curl"])


def particles_from_scene(scene: dict, physics: Physics) -> Particles:
    arrays = make_initial_conditions(scene["initial_conditions"], scene["dimension"], scene["physics"]["gamma"])
    n = arrays["pos"].shape[0]
    p = Particles(n, effects=physics.effects())
    p.add(arrays["pos"], arrays["vel"], arrays["mass"], arrays["h"], arrays["rho"], arrays["eint"])
    return p


def _atomic_write_text(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    tmp.write_text(text)
    os.replace(tmp, path)


class Run:
    """One scene run into ``out``; ``execute()`` returns the record dict."""

    def __init__(self, scene: dict, out, resume: bool = False):
        self.scene = scene
        self.out = Path(out)
        self.resume = resume
        self.case_id = scene["name"]
        self.version = code_version()
        self.scene_yaml = scene_mod.dump(scene)
        self.record = {"case_id": self.case_id, "config": scene, "status": "running", "error": None,
                       "t_end": scene["time"]["t_end"], "steps": 0, "particle_steps": 0, "wall_s": 0.0,
                       "cpu_s": 0.0, "compile_s": 0.0, "code_version": self.version, "host": socket.gethostname(),
                       "health": {}}
        self._stop_signal = None

    # -- files ------------------------------------------------------------------------------
    def write_record(self) -> None:
        _atomic_write_text(self.out / "record.json", json.dumps(self.record, indent=2, default=_jsonable) + "\n")

    def write_snapshot(self, sim: Simulation, index: int) -> None:
        p = sim.p
        n = p.n
        fields = {"ParticleIDs": p.ids[:n], "Coordinates": p.pos[:n], "Velocities": p.vel[:n],
                  "Masses": p.mass[:n], "Density": p.rho[:n], "InternalEnergy": p.eint[:n],
                  "SmoothingLength": p.h[:n], "Pressure": sim.pressure(), "NeighbourCount": p.nnb[:n],
                  "VelocityDivergence": p.divv[:n]}
        b = self.scene["boundaries"]
        box = float(b["box_hi"][0] - b["box_lo"][0]) if b["periodic"] else 0.0
        write_snapshot(snapshot_path(self.out, index), fields, time=sim.t, step=sim.step_count,
                       dimension=self.scene["dimension"], case_id=self.case_id, code_version=self.version,
                       config_yaml=self.scene_yaml, units=CODE_UNITS, box_size=box)

    def write_checkpoint(self, sim: Simulation, next_snapshot: int, rates_rows: list) -> None:
        """Full state, written to a temporary file then renamed over the previous checkpoint."""
        path = self.out / CHECKPOINT
        tmp = self.out / f".{CHECKPOINT}.tmp-{os.getpid()}"
        with h5py.File(tmp, "w") as f:
            for name in sim.p.fields:
                f.create_dataset(name, data=getattr(sim.p, name)[: sim.p.n])
            f.attrs.update({"t": sim.t, "step": sim.step_count, "particle_steps": sim.particle_steps,
                            "next_id": sim.p.next_id, "next_snapshot": next_snapshot, "yaml": self.scene_yaml,
                            "energy0": self._e0})
            f.create_dataset("rates", data=np.asarray(rates_rows, dtype=float).reshape(-1, 5))
        os.replace(tmp, path)

    def load_checkpoint(self, sim: Simulation):
        path = self.out / CHECKPOINT
        try:
            with h5py.File(path, "r") as f:
                if f.attrs["yaml"] != self.scene_yaml:
                    raise scene_mod.SceneError(
                        f"--resume: the checkpoint in {self.out} belongs to a different scene configuration")
                n = f["ids"].shape[0]
                p = sim.p
                if n > p.capacity:
                    p._grow(n)
                p.n = n
                for name in p.fields:
                    getattr(p, name)[:n] = f[name][...]
                sim.t = float(f.attrs["t"])
                sim.step_count = int(f.attrs["step"])
                sim.particle_steps = int(f.attrs["particle_steps"])
                p.next_id = int(f.attrs["next_id"])
                self._e0 = float(f.attrs["energy0"])
                return int(f.attrs["next_snapshot"]), [list(r) for r in f["rates"][...]]
        except (OSError, KeyError) as exc:
            raise scene_mod.SceneError(f"--resume: checkpoint {path} is missing or corrupt ({exc})") from None

    # -- the run ----------------------------------------------------------------------------
    def execute(self) -> dict:
        self.out.mkdir(parents=True, exist_ok=True)
        _atomic_write_text(self.out / "scene.yaml", self.scene_yaml)
        wall0, cpu0 = time.perf_counter(), time.process_time()
        handlers = self._install_signal_handlers()
        sim = None
        try:
            t_compile = time.perf_counter()
            physics = physics_from_scene(self.scene)
            particles = particles_from_scene(self.scene, physics)
            tcfg = self.scene["time"]
            ocfg = self.scene["output"]
            sim = Simulation(physics, particles, t0=tcfg["t_start"],
                             dt_max=min(ocfg["dt_snapshot"], ocfg["dt_rates"]))
            self.record["compile_s"] = time.perf_counter() - t_compile
            self._e0 = sim.totals()["energy"]
            self._p0 = sim.totals()["momentum"]
            if self.resume and (self.out / CHECKPOINT).exists():
                next_snap, rates = self.load_checkpoint(sim)
                log.info("resumed %s at t = %.6g (step %d)", self.case_id, sim.t, sim.step_count)
            else:
                next_snap, rates = 0, []
            self._loop(sim, next_snap, rates)
            self.record["status"] = "completed"
        except HealthError as exc:
            self.record.update(status="failed", error=str(exc))
            log.error("run failed: %s", exc)
        except Interrupted as exc:
            self.record.update(status="interrupted", error=str(exc))
            log.warning("%s", exc)
        finally:
            self._restore_signal_handlers(handlers)
            self.record["wall_s"] = time.perf_counter() - wall0
            self.record["cpu_s"] = time.process_time() - cpu0
            if sim is not None:
                self.record.update(steps=sim.step_count, particle_steps=sim.particle_steps,
                                   health=self._health(sim))
            self.write_record()
        return self.record

    def _loop(self, sim: Simulation, next_snap: int, rates: list) -> None:
        tcfg, ocfg = self.scene["time"], self.scene["output"]
        t0, t_end = tcfg["t_start"], tcfg["t_end"]
        dt_snap, dt_rates = ocfg["dt_snapshot"], ocfg["dt_rates"]
        n_snap = int(np.ceil((t_end - t0) / dt_snap - 1e-9))
        snap_times = [min(t0 + k * dt_snap, t_end) for k in range(n_snap + 1)]
        n_rate = int(np.ceil((t_end - t0) / dt_rates - 1e-9))
        rate_times = [min(t0 + k * dt_rates, t_end) for k in range(n_rate + 1)]
        events = sorted(set(snap_times) | set(rate_times))
        last_log = time.perf_counter()
        t_wall = time.perf_counter()
        steps_at_start = sim.particle_steps
        for t_event in events:
            if t_event < sim.t - 1e-12 * max(1.0, abs(sim.t)):
                continue
            while sim.t < t_event - 1e-12 * max(1.0, abs(t_event)):
                if sim.step_count >= tcfg["max_steps"]:
                    raise HealthError(f"time.max_steps = {tcfg['max_steps']} reached at t = {sim.t:.6g} "
                                      f"(dt = {sim.last_dt:.3g}, limited by {sim.dt_limiter})",
                                      step=sim.step_count, quantity="steps")
                dt = min(sim.next_dt(), t_event - sim.t)
                sim.step(dt)
                if self._stop_signal:
                    raise Interrupted(f"{self._stop_signal} received at t = {sim.t:.6g}, step {sim.step_count}; "
                                      f"rerun with --resume to continue from the last checkpoint")
                now = time.perf_counter()
                if now - last_log > ocfg["log_every_s"]:
                    rate = (sim.particle_steps - steps_at_start) / max(now - t_wall, 1e-9)
                    frac = (sim.t - t0) / (t_end - t0)
                    eta = (now - t_wall) * (1 - frac) / max(frac, 1e-12)
                    log.info("t = %.5g / %.5g  dt = %.3g (%s)  N = %d  %.3g particle-steps/s  ETA %.0f s",
                             sim.t, t_end, sim.last_dt, sim.dt_limiter, sim.p.n, rate, eta)
                    last_log = now
            if t_event in rate_times and (not rates or rates[-1][0] < t_event):
                rates.append([sim.t, sim.p.n, 0, 0, 0])
                self._write_rates(rates)
            if next_snap < len(snap_times) and abs(t_event - snap_times[next_snap]) <= 1e-12 * max(1, abs(t_event)):
                self.write_snapshot(sim, next_snap)
                next_snap += 1
                self.write_checkpoint(sim, next_snap, rates)

    def _write_rates(self, rows: list) -> None:
        lines = ["time,n_domain,injected,accreted,lost"]
        lines += [f"{r[0]:.10g},{int(r[1])},{int(r[2])},{int(r[3])},{int(r[4])}" for r in rows]
        _atomic_write_text(self.out / "rates.csv", "\n".join(lines) + "\n")

    def _health(self, sim: Simulation) -> dict:
        p = sim.p
        n = p.n
        tot = sim.totals()
        scale = float(np.sum(p.mass[:n] * np.linalg.norm(p.vel[:n], axis=1))) or 1.0
        finite = np.isfinite(p.rho[:n]).all() and np.isfinite(p.eint[:n]).all()
        return {
            "nonfinite_events": 0 if finite else 1,
            "min_density": float(p.rho[:n].min()) if n else None,
            "min_internal_energy": float(p.eint[:n].min()) if n else None,
            "energy_error": abs(tot["energy"] - self._e0) / abs(self._e0) if self._e0 else None,
            "momentum_error": float(np.linalg.norm(tot["momentum"] - self._p0)) / scale,
        }

    def _install_signal_handlers(self):
        def handler(signum, _frame):
            self._stop_signal = signal.Signals(signum).name

        old = {}
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                old[sig] = signal.signal(sig, handler)
            except ValueError:  # not the main thread (e.g. under a test runner thread)
                pass
        return old

    @staticmethod
    def _restore_signal_handlers(old):
        for sig, h in old.items():
            signal.signal(sig, h)


def _jsonable(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def run_scene(path, out, overrides=(), resume=False) -> dict:
    """Load, validate and run a scene file; returns the record."""
    scene = scene_mod.load_scene(path, overrides)
    return Run(scene, out, resume=resume).execute()
