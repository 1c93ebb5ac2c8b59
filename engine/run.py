"""Run one scene to an output directory (SPEC §10): snapshots, rates.csv, energy.csv, record.json, checkpoints.

Layout of ``DIR``::

    scene.yaml             the resolved scene (what was run)
    snapshots/snap_NNNNN.h5
    rates.csv              time,n_domain,injected,accreted,lost (cumulative counts)
    energy.csv             the energy budget at the same times (``ENERGY_COLUMNS``): where the budget
                           error of record.json accrued, and beside which rejected steps
    record.json            status, timings, health counters
    .last_record.json      a copy of record.json that the pipeline does not own: Snakemake deletes
                           the output record.json of a job that failed or was interrupted, and this
                           keeps that run's timings and health counters (``lmcb run`` reads its status)
    checkpoint.h5          full state (and checkpoint.prev.h5, the one before)

Every file is written atomically (temporary file + rename), so a killed run never leaves a
half-written file under a final name. Checkpoints are written at every snapshot, every
``output.checkpoint_every_s`` seconds of wall time and when SIGINT or SIGTERM stops the
run; ``--resume`` continues from the newest valid one and reaches the same final state,
bit for bit, as a run that was never interrupted. A resume may change how the run is
integrated or where it ends, and nothing else (``lmcb.engine.scene.RESUMABLE_KEYS``: ``--resume
--set time.block_levels=3`` continues a global-step run with block steps, ``--set
physics.viscosity.c_visc=1`` with longer viscous steps, ``--set time.t_end=150`` takes it further); record.json lists each such
change under ``integration_changes`` with the time and step it took effect, and each invocation
under ``legs`` with its code version and where it took the run up.
"""
from __future__ import annotations

import json
import logging
import signal
import socket
import time
from pathlib import Path

import numpy as np

from lmcb.engine import checkpoint, limits, rundir
from lmcb.engine import scene as scene_mod
# The scene's builders live in lmcb.engine.assemble; imported from here too by tests and benchmarks.
from lmcb.engine.assemble import (effects_from_scene, particles_from_scene, physics_from_scene,  # noqa: F401
                                  units_of_scene)
from lmcb.engine.atomic import describe_io_error, jsonable, write_text_atomic
from lmcb.engine.domain import Accounting
from lmcb.engine.health import ENERGY_BUDGET_MAX, HealthError
from lmcb.engine.injection import L1Injector
from lmcb.engine.particles import Particles
from lmcb.engine.physics.external import roche_potential_array
from lmcb.engine.progress import Progress
from lmcb.engine.provenance import code_version
from lmcb.engine.scheme import Physics
from lmcb.engine.simulation import Simulation
from lmcb.engine.snapshots import list_snapshots, snapshot_path, write_snapshot
from lmcb.engine.units import CODE_UNITS

log = logging.getLogger("lmcb.run")


#: energy.csv's columns: the domain's kinetic, thermal and (binary frame) Roche potential energy;
#: what left it (accreted, lost) and entered it (initial, injected), each the sum of m (v^2/2 + eps
#: + Phi) at the crossing; the signed budget error (E_domain + E_out - E_in) / |E_in|, whose
#: magnitude is record.json's ``health.energy_error``; the cumulative rejected steps and particle-steps.
ENERGY_COLUMNS = ("time", "kinetic", "thermal", "potential", "accreted", "lost", "initial", "injected",
                  "budget_error", "rejected_steps", "particle_steps")
LAST_RECORD = ".last_record.json"
LAST_STATUS = ".last_status.json"  # the status alone, written by earlier versions (still read)


def _extends(changes: list) -> bool:
    """Whether a checkpoint's admitted changes move t_end later and change nothing else that is
    integrated (a new description is allowed)."""
    later = {c["key"]: c["to"] > c["from"] for c in changes if c["key"] != "description"}
    return later == {"time.t_end": True}


class Interrupted(RuntimeError):
    """SIGINT or SIGTERM arrived; the run stopped at the end of a step."""


def load_checkpoint(run_dir):
    """The ``Simulation`` as a run directory's newest valid checkpoint holds it, built with the physics
    of its ``scene.yaml``: for analyses of a run's state (``benchmarks/xsph_drift_work.py``). Nothing
    in ``run_dir`` is written."""
    run_dir = Path(run_dir)
    if not checkpoint.exists(run_dir):
        raise FileNotFoundError(f"{run_dir}: no checkpoint to load (a run directory holds checkpoint.h5)")
    sim, _, _ = Run(scene_mod.load_scene(run_dir / "scene.yaml"), run_dir, resume=True)._start()
    return sim


class Run:
    """One scene run into ``out``; ``execute()`` returns the record dict.

    Parameters
    ----------
    scene : dict
        A resolved scene (``lmcb.engine.scene.load_scene``).
    out : path
        Output directory.
    resume : bool or "if-same"
        Continue from the newest valid checkpoint in ``out`` (a fresh start when there is none).
        ``"if-same"`` also starts fresh when the checkpoints are of another scene or unusable
        (the pipeline: an edited case reruns from the start) instead of refusing, and when the run
        here completed or failed, except that a completed run asked for a later ``time.t_end``
        continues. A checkpoint
        whose scene differs only in ``RESUMABLE_KEYS`` is of the same scene for both.
    stop_after_steps : int, optional
        Stop as if interrupted after this many steps of this invocation (tests of restart).
    force : bool
        Start afresh even where ``out`` holds a run or other files (``--force``): the run's own
        files are replaced (``announce`` says which), files of other names are kept. Without it
        (and without ``resume``) such a directory is refused (``lmcb.engine.rundir``).
    allow_large : bool
        Skip the resource bounds of ``lmcb.engine.limits`` (``--allow-large``).
    announce : callable, optional
        Receives the sentence saying what ``force`` replaces (default: a warning in the log).
    """

    def __init__(self, scene: dict, out, resume: bool = False, stop_after_steps: int | None = None,
                 force: bool = False, allow_large: bool = False, announce=None):
        if force and resume:
            raise ValueError("Run: force and resume exclude each other")
        self.scene = scene
        self.out = Path(out) if not isinstance(out, str) or out.strip() else out
        self.resume = resume
        self.force = force
        self.allow_large = allow_large
        self.announce = announce or (lambda text: log.warning("%s", text))
        self.stop_after_steps = stop_after_steps
        self.case_id = scene["name"]
        self.version = code_version()
        self.scene_yaml = scene_mod.dump(scene)
        self.record = {"case_id": self.case_id, "config": scene, "status": "running", "error": None,
                       "t_end": scene["time"]["t_end"], "t_reached": None, "steps": 0, "particle_steps": 0,
                       "wall_s": 0.0, "cpu_s": 0.0, "compile_s": 0.0, "code_version": self.version,
                       "host": socket.gethostname(), "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                       "resumed_from": None, "integration_changes": [], "legs": [], "timed_from": None,
                       "health": {}}
        # Timings of the legs before this one (from the checkpoint): wall_s, cpu_s and compile_s of
        # the record are the run's totals since ``timed_from``, this leg's are ``leg_*``.
        self._carried = {"wall_s": 0.0, "cpu_s": 0.0, "compile_s": 0.0}
        self._wall0 = self._cpu0 = None
        self._stop_signal = None
        self._baseline = None
        self._energy_rows: list = []  # energy.csv, one row per rate sample (ENERGY_COLUMNS)
        self._initial = None
        self.accounting = Accounting()
        units = units_of_scene(scene)
        self.units_dict = units.as_dict() if units is not None else dict(CODE_UNITS)
        self.record["units"] = self.units_dict

    # -- files ------------------------------------------------------------------------------
    def write_record(self) -> None:
        text = json.dumps(self.record, indent=2, default=jsonable) + "\n"
        # LAST_RECORD: a copy that survives the pipeline deleting record.json of a failed or interrupted job.
        for name in ("record.json", LAST_RECORD):
            try:
                write_text_atomic(self.out / name, text)
            except OSError:
                # A record that cannot be replaced (a full disk) must not stay behind with an older status.
                (self.out / name).unlink(missing_ok=True)
                raise

    def _previous_status(self) -> str | None:
        for name in (LAST_RECORD, LAST_STATUS):
            try:
                return json.loads((self.out / name).read_text())["status"]
            except (OSError, ValueError, KeyError):
                continue
        return None

    def write_snapshot(self, sim: Simulation, index: int) -> None:
        p = sim.p
        n = p.n
        fields = {"ParticleIDs": p.ids[:n], "Coordinates": p.pos[:n], "Velocities": p.vel[:n],
                  "Masses": p.mass[:n], "Density": p.rho[:n], "InternalEnergy": p.eint[:n],
                  "SmoothingLength": p.h[:n], "Pressure": sim.pressure(), "NeighbourCount": p.nnb[:n],
                  "VelocityDivergence": p.divv[:n]}
        for name, array in sim.physics.term.snapshot.items():  # the dissipation's own (Alpha of av_mm)
            fields[name] = getattr(p, array)[:n]
        b = self.scene["boundaries"]
        box = float(b["box_hi"][0] - b["box_lo"][0]) if b["periodic"] else 0.0
        write_snapshot(snapshot_path(self.out, index), fields, time=sim.t, step=sim.step_count,
                       dimension=self.scene["dimension"], case_id=self.case_id, code_version=self.version,
                       config_yaml=self.scene_yaml, units=self.units_dict, box_size=box)

    def save_checkpoint(self, sim: Simulation, next_snapshot: int, rates: list) -> None:
        clock = {"t": sim.t, "step": sim.step_count, "particle_steps": sim.particle_steps,
                 "energy0": self._baseline["energy"], "rejected_steps": sim.rejected_steps, "min_dt": sim.min_dt,
                 **{f"timed_{k}": v for k, v in self._timings().items()},
                 **{f"timed_from_{k}": v for k, v in self.record["timed_from"].items()}}
        loop = {"next_snapshot": next_snapshot, "rates": np.asarray(rates, dtype=float).reshape(-1, 5),
                "energy": np.asarray(self._energy_rows, dtype=float).reshape(-1, len(ENERGY_COLUMNS)),
                "momentum0": self._baseline["momentum"],
                "accounting": np.bytes_(json.dumps(self.accounting.as_dict())),
                "integration_changes": np.bytes_(json.dumps(self.record["integration_changes"], default=jsonable)),
                "legs": np.bytes_(json.dumps(self.record["legs"], default=jsonable))}
        if sim.blocks is not None:
            loop["block_counters"] = sim.blocks.state()
            # a stiff term's caps (particle id -> longest step): a resume must step as the run would
            caps = sim.stiff_caps
            loop["stiff_cap_ids"] = np.fromiter(caps.keys(), dtype=np.int64, count=len(caps))
            loop["stiff_cap_dt"] = np.fromiter(caps.values(), dtype=np.float64, count=len(caps))
        checkpoint.save(self.out, sim.p, clock, loop, self.scene_yaml, check=self._checkpoint_problem)
        self._last_checkpoint = time.perf_counter()

    def _checkpoint_problem(self, clock: dict, loop: dict) -> str | None:
        """The scene's checks of a checkpoint (``checkpoint.load_latest``'s ``check``): its time
        within the scene's, its next snapshot within the scene's list."""
        t = self.scene["time"]
        t_ck = float(clock["t"])
        tol = 1e-9 * max(1.0, abs(t["t_start"]), abs(t["t_end"]))
        if not t["t_start"] - tol <= t_ck <= t["t_end"] + tol:
            return f"its time t = {t_ck!r} lies outside time.t_start = {t['t_start']!r} .. time.t_end = {t['t_end']!r}"
        if "next_snapshot" in loop:
            snaps = len(self._event_times()[0])
            if int(loop["next_snapshot"]) > snaps:
                return f"next_snapshot = {int(loop['next_snapshot'])} is beyond the scene's {snaps} snapshots"
        return None

    def _timings(self) -> dict:
        """wall_s, cpu_s and compile_s since ``timed_from``: the earlier legs' and this one's so far."""
        leg = {"wall_s": time.perf_counter() - self._wall0, "cpu_s": time.process_time() - self._cpu0,
               "compile_s": self.record.get("leg_compile_s", 0.0)}
        return {k: self._carried[k] + leg[k] for k in self._carried}

    def _clear_previous_outputs(self) -> None:
        """A fresh start must not mix with files of an earlier run in the same directory."""
        for path in list_snapshots(self.out):
            path.unlink()
        for name in (checkpoint.CURRENT, checkpoint.PREVIOUS, "rates.csv", "energy.csv", "record.json", LAST_RECORD,
                     LAST_STATUS, rundir.PARTIAL):
            (self.out / name).unlink(missing_ok=True)

    # -- set-up -----------------------------------------------------------------------------
    def _start(self):
        """Simulation and loop state: from the checkpoint (resume) or from the initial conditions."""
        physics = physics_from_scene(self.scene)
        if self.resume and checkpoint.exists(self.out):
            particles = Particles(1, effects=physics.effects())
            clock, loop, path, changes = checkpoint.load_latest(self.out, particles, self.scene_yaml,
                                                                scene_mod.resumable_changes,
                                                                check=self._checkpoint_problem)
            self.accounting = Accounting.from_dict(json.loads(bytes(loop["accounting"]).decode()))
            earlier = _loop_json(loop, "integration_changes", [])
            sim = Simulation(physics, particles, t0=float(clock["t"]), dt_max=self._dt_max(), initialise=False,
                             effects=effects_from_scene(self.scene, physics, self.accounting),
                             dt_empty=self._dt_empty(physics))
            absent = loop.get(checkpoint.ABSENT_DERIVED, [])
            if absent:
                log.warning("%s: %s lacks the derived arrays %s (written before this version derived them): "
                            "evaluating the checkpoint's state again", self.case_id, path.name, ", ".join(absent))
                sim.scheme.derivatives(sim.p)
            sim.step_count = int(clock["step"])
            sim.particle_steps = int(clock["particle_steps"])
            sim.rejected_steps = int(clock.get("rejected_steps", 0))  # absent in older checkpoints
            sim.min_dt = float(clock.get("min_dt", np.inf))
            if sim.blocks is not None and "block_counters" in loop:  # absent in older checkpoints
                sim.blocks.restore_state(loop["block_counters"])
                if "stiff_cap_ids" in loop:  # absent in checkpoints written before the caps were kept
                    sim.stiff_caps = {int(i): float(c) for i, c in zip(loop["stiff_cap_ids"], loop["stiff_cap_dt"])}
            self._baseline = {"energy": float(clock["energy0"]), "momentum": np.asarray(loop["momentum0"])}
            # absent in older checkpoints: energy.csv then starts at the resume
            self._energy_rows = [list(r) for r in loop["energy"]] if "energy" in loop else []
            self.record["resumed_from"] = str(path.name)
            log.info("%s: resumed from %s at t = %.6g (step %d)", self.case_id, path.name, sim.t, sim.step_count)
            now = [{"t": sim.t, "step": sim.step_count, **c} for c in changes]
            for c in now:
                log.warning("%s: %s changes from %r to %r at t = %.6g (step %d): %s (recorded as "
                            "integration_changes)", self.case_id, c["key"], c["from"], c["to"], sim.t,
                            sim.step_count, scene_mod.RESUMABLE_KEYS[c["key"]])
            self.record["integration_changes"] = earlier + now
            self.record["legs"] = _loop_json(loop, "legs", []) + [self._leg(sim)]
            if "timed_from_t" in clock:
                self.record["timed_from"] = {k: clock[f"timed_from_{k}"].item() for k in ("t", "step", "particle_steps")}
                self._carried = {k: float(clock[f"timed_{k}"]) for k in self._carried}
            else:  # a checkpoint older than the timings it would carry: time from here
                self.record["timed_from"] = {"t": sim.t, "step": sim.step_count, "particle_steps": sim.particle_steps}
            return sim, int(loop["next_snapshot"]), [list(r) for r in loop["rates"]]
        if self.resume:
            log.info("%s: no checkpoint in %s, starting from the initial conditions", self.case_id, self.out)
        self._clear_previous_outputs()
        particles = self._initial if self._initial is not None else particles_from_scene(self.scene, physics)
        sim = Simulation(physics, particles, t0=self.scene["time"]["t_start"], dt_max=self._dt_max(),
                         effects=effects_from_scene(self.scene, physics, self.accounting),
                         dt_empty=self._dt_empty(physics))
        if particles.n:
            from lmcb.engine.domain import Tally

            self.accounting.initial = Tally()
            phi = np.zeros(particles.n)
            if sim.binary is not None:
                b = sim.binary
                roche_potential_array(particles.pos, particles.n, b.m1, b.m2, b.separation, b.omega, phi)
            self.accounting.initial.add(particles.mass[: particles.n], particles.vel[: particles.n],
                                        particles.eint[: particles.n], phi)
        totals = sim.totals()
        self._baseline = {"energy": totals["energy"], "momentum": totals["momentum"]}
        self._energy_rows = []
        self.record["timed_from"] = {"t": sim.t, "step": 0, "particle_steps": 0}
        self.record["legs"] = [self._leg(sim)]
        return sim, 0, []

    def _leg(self, sim: Simulation) -> dict:
        """Where this invocation took the run up, and with which code: a run resumed across sessions
        names every version that integrated part of it (``legs``, carried in the checkpoint)."""
        return {"code_version": self.version, "host": self.record["host"], "started": self.record["started"],
                "t": sim.t, "step": sim.step_count}

    def _dt_empty(self, physics: Physics):
        """Step while the domain is empty: a fraction of the time a new particle takes to leave its site."""
        for effect in effects_from_scene(self.scene, physics, Accounting()):
            if isinstance(effect, L1Injector):
                return physics.c_cfl * effect.delta / effect.v_inj
        return None

    def _dt_max(self) -> float:
        o = self.scene["output"]
        return min(o["dt_snapshot"], o["dt_rates"])

    # -- the run ----------------------------------------------------------------------------
    def _mode(self) -> str:
        """How the run treats what ``out`` holds (``lmcb.engine.rundir.check_contents``)."""
        if self.force:
            return "force"
        return {"if-same": "if-same", True: "resume"}.get(self.resume, "fresh")

    def _same_scene(self, stored_yaml: str) -> bool:
        if stored_yaml == self.scene_yaml:
            return True
        try:
            return scene_mod.resumable_changes(stored_yaml, self.scene_yaml) is not None
        except Exception:  # noqa: BLE001  (an unreadable scene.yaml is not this scene's)
            return False

    def check_scene(self) -> Physics:
        """Refuse a scene that cannot start (bad physics, beyond the resource bounds, initial
        conditions that cannot be built) before anything is written."""
        try:
            physics = physics_from_scene(self.scene)
        except ValueError as exc:
            raise scene_mod.SceneError(str(exc)) from None
        if not self.allow_large:
            fresh = not (self.resume and checkpoint.exists(self.out))
            limits.check(self.scene, physics.effects(), out=self.out if fresh else None)
        self._initial = particles_from_scene(self.scene, physics)
        return physics

    def check_checkpoint(self, physics: Physics) -> None:
        """With ``resume``: refuse (or, ``"if-same"``, give up) a checkpoint that cannot be resumed."""
        if not (self.resume and checkpoint.exists(self.out)):
            return
        try:
            _, _, _, changes = checkpoint.load_latest(self.out, Particles(1, effects=physics.effects()),
                                                      self.scene_yaml, scene_mod.resumable_changes,
                                                      check=self._checkpoint_problem, warn=False)
            previous = self._previous_status()
            if self.resume != "if-same" or previous not in ("completed", "failed"):
                return
            if previous == "completed" and _extends(changes):
                # A later t_end asks for more of the same run (as the paper's t = 100 -> 150): continue it.
                log.info("%s: the run here completed; continuing it to the later time.t_end", self.case_id)
                return
            # The pipeline asks again for a run that finished (or failed): a rerun, not a resume.
            log.info("%s: the last run here %s; rerunning from the initial conditions", self.case_id, previous)
            self.resume = False
        except checkpoint.CheckpointError as exc:
            if self.resume != "if-same":
                raise
            # The pipeline's mode: a checkpoint of an edited case belongs to another experiment.
            log.warning("%s: not resuming (%s); starting from the initial conditions", self.case_id, exc)
            self.resume = False

    def validate(self) -> None:
        """Refuse a run that cannot start, writing nothing (the checks ``execute`` makes first)."""
        self.out = rundir.check_path(self.out)
        physics = self.check_scene()
        rundir.probe(self.out)
        rundir.check_contents(self.out, self._mode(), self._same_scene)
        self.check_checkpoint(physics)

    def execute(self) -> dict:
        """Run under the directory's lock (``lmcb.engine.rundir``); returns the record.

        Refusals before the lock is taken write nothing; under the lock the directory's contents
        are checked again (another run may have written them meanwhile), then the checkpoint, and
        the temporaries of a crashed run are removed.
        """
        self.out = rundir.check_path(self.out)
        physics = self.check_scene()
        rundir.probe(self.out)
        rundir.check_contents(self.out, self._mode(), self._same_scene)
        try:
            self.out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise rundir.RunDirError(f"cannot create the output directory {self.out}: {exc.strerror}") from None
        with rundir.Lock(self.out, self.case_id) as lock:
            if lock.previous:  # the kernel released a run's lock as it ended, however it ended
                log.info("%s: %s was last locked by pid %s on %s, which has ended", self.case_id, self.out,
                         lock.previous.get("pid"), lock.previous.get("host"))
            replaced = rundir.check_contents(self.out, self._mode(), self._same_scene)
            self.check_checkpoint(physics)
            if replaced:
                self.announce(f"--force: {replaced}")
            removed = rundir.clean_temporaries(self.out)
            if removed:
                log.info("%s: removed %d temporary file(s) of an earlier run: %s", self.case_id, len(removed),
                         ", ".join(removed))
            return self._execute()

    def _execute(self) -> dict:
        self._wall0, self._cpu0 = wall0, cpu0 = time.perf_counter(), time.process_time()
        handlers = self._install_signal_handlers()
        sim = None
        try:
            write_text_atomic(self.out / "scene.yaml", self.scene_yaml)
            sim, next_snap, rates = self._start()
            self.record["leg_compile_s"] = time.perf_counter() - wall0
            self._last_checkpoint = time.perf_counter()
            self._loop(sim, next_snap, rates)
            self.record["status"] = "completed"
        except HealthError as exc:
            self.record.update(status="failed", error=str(exc))
            self.record["health_error"] = {"particle_id": exc.particle_id, "step": exc.step, "quantity": exc.quantity}
            log.error("%s failed: %s (last good checkpoint kept)", self.case_id, exc)
        except Interrupted as exc:
            self.record.update(status="interrupted", error=str(exc))
            log.warning("%s", exc)
        except OSError as exc:  # a full disk, an I/O error: the run ends, its record says where and why
            info = describe_io_error(exc)
            self.record.update(status="failed", io_error=info,
                               error=f"I/O error writing {info['file']}: {info['message']} "
                                     f"(errno {info['errno']}{' ' + info['code'] if info['code'] else ''})")
            log.error("%s failed: %s (last good checkpoint kept)", self.case_id, self.record["error"])
        except Exception as exc:  # a bug, not a physics failure: record it, then let it surface
            self.record.update(status="failed", error=f"internal error: {exc.__class__.__name__}: {exc}")
            raise
        finally:
            self._restore_signal_handlers(handlers)
            self.record.update(self._timings())
            self.record["leg_wall_s"] = time.perf_counter() - wall0
            if sim is not None:
                self.record.update(steps=sim.step_count, particle_steps=sim.particle_steps, t_reached=sim.t,
                                   health=self._health(sim), accounting=self.accounting.as_dict(),
                                   n_final=sim.p.n)
                if sim.blocks is not None:
                    self.record["block_steps"] = sim.blocks.counters()
            self.record["finished"] = time.strftime("%Y-%m-%dT%H:%M:%S%z")
            try:
                self.write_record()
            except OSError as exc:  # the disk is full even for the record: say so on stderr (lmcb.cli)
                info = describe_io_error(exc)
                self.record["record_error"] = f"could not write {info['file']}: {info['message']} (errno {info['errno']})"
                log.error("%s: %s", self.case_id, self.record["record_error"])
        return self.record

    def _event_times(self):
        t, o = self.scene["time"], self.scene["output"]
        t0, t_end = t["t_start"], t["t_end"]

        def grid(dt):
            k = int(np.ceil((t_end - t0) / dt - 1e-9))
            return [min(t0 + i * dt, t_end) for i in range(k + 1)]

        return grid(o["dt_snapshot"]), grid(o["dt_rates"])

    def _loop(self, sim: Simulation, next_snap: int, rates: list) -> None:
        tcfg, ocfg = self.scene["time"], self.scene["output"]
        snap_times, rate_times = self._event_times()
        rate_set = set(rate_times)
        progress = Progress(tcfg["t_start"], tcfg["t_end"], ocfg["log_every_s"], self.case_id, t_leg=sim.t)
        steps_here = 0
        try:
            for t_event in sorted(set(snap_times) | rate_set):
                while sim.t < t_event - 1e-12 * max(1.0, abs(t_event)):
                    if sim.step_count >= tcfg["max_steps"]:
                        raise HealthError(f"time.max_steps = {tcfg['max_steps']} reached at t = {sim.t:.6g} "
                                          f"(dt = {sim.last_dt:.3g}, limited by {sim.dt_limiter})",
                                          step=sim.step_count, quantity="steps")
                    sim.step(min(sim.next_dt(), t_event - sim.t))
                    steps_here += 1
                    progress.update(sim)
                    if self.stop_after_steps is not None and steps_here >= self.stop_after_steps:
                        self._stop_signal = self._stop_signal or "stop_after_steps"
                    if self._stop_signal:
                        self.save_checkpoint(sim, next_snap, rates)
                        raise Interrupted(f"{self._stop_signal} received at t = {sim.t:.6g}, step {sim.step_count}; "
                                          "a checkpoint was written: rerun with --resume to continue")
                    if time.perf_counter() - self._last_checkpoint > ocfg["checkpoint_every_s"]:
                        self.save_checkpoint(sim, next_snap, rates)
                if t_event in rate_set and (not rates or rates[-1][0] < t_event - 1e-12 * max(1.0, abs(t_event))):
                    acc = self.accounting
                    rates.append([sim.t, sim.p.n, acc.injected.count, acc.accreted.count, acc.lost.count])
                    self._write_rates(rates)
                    self._energy_rows.append(self._energy_row(sim))
                    self._write_energy()
                if next_snap < len(snap_times) and abs(t_event - snap_times[next_snap]) <= 1e-12 * max(1, abs(t_event)):
                    self.write_snapshot(sim, next_snap)
                    self._check_energy_budget(sim)
                    next_snap += 1
                    self.save_checkpoint(sim, next_snap, rates)
        finally:
            progress.close()

    def _write_rates(self, rows: list) -> None:
        lines = ["time,n_domain,injected,accreted,lost"]
        lines += [f"{r[0]:.10g},{int(r[1])},{int(r[2])},{int(r[3])},{int(r[4])}" for r in rows]
        write_text_atomic(self.out / "rates.csv", "\n".join(lines) + "\n")

    def _energy_row(self, sim: Simulation) -> list:
        """One row of energy.csv (``ENERGY_COLUMNS``) for the state now."""
        tot = sim.totals()
        a = self.accounting
        e_now, e0 = self._budget(tot)
        return [sim.t, tot["kinetic"], tot["thermal"], tot["potential"], a.accreted.energy, a.lost.energy,
                a.initial.energy, a.injected.energy, (e_now - e0) / abs(e0) if e0 else float("nan"),
                sim.rejected_steps, sim.particle_steps]

    def _write_energy(self) -> None:
        lines = [",".join(ENERGY_COLUMNS)]
        lines += [",".join(f"{v:.10g}" for v in r[:-2]) + f",{int(r[-2])},{int(r[-1])}" for r in self._energy_rows]
        write_text_atomic(self.out / "energy.csv", "\n".join(lines) + "\n")

    def _budget(self, tot: dict) -> tuple:
        """(E_now, E_in) of the energy budget: what is in the domain plus what left, against what was
        there plus what entered (the energy at t_start for a run nothing enters); E_in is None when
        there is nothing to measure against."""
        a = self.accounting
        budget_in = a.initial.energy + a.injected.energy if (a.injected.count or a.initial.count) else None
        e0 = budget_in if budget_in is not None and a.injected.count else (
            self._baseline["energy"] if self._baseline else None)
        return tot["energy"] + a.accreted.energy + a.lost.energy, e0

    def _check_energy_budget(self, sim: Simulation) -> None:
        """Say once, in the log and in record.json, when the energy budget's error first exceeds
        ``ENERGY_BUDGET_MAX`` (the run goes on: its state is finite and positive)."""
        if "energy_budget_exceeded" in self.record:
            return
        error = self._health(sim)["energy_error"]
        if error is not None and error > ENERGY_BUDGET_MAX:
            self.record["energy_budget_exceeded"] = {"t": float(sim.t), "energy_error": float(error)}
            log.warning("%s: the energy budget is off by %.3g x the energy given at t = %.6g (> %g): the run "
                        "made or lost more energy than it was given; its claims will not be judged",
                        self.case_id, error, sim.t, ENERGY_BUDGET_MAX)

    def _health(self, sim: Simulation) -> dict:
        p = sim.p
        n = p.n
        tot = sim.totals()
        scale = float(np.sum(p.mass[:n] * np.linalg.norm(p.vel[:n], axis=1))) or 1.0
        finite = bool(np.isfinite(p.rho[:n]).all() and np.isfinite(p.eint[:n]).all()
                      and np.isfinite(p.pos[:n]).all() and np.isfinite(p.vel[:n]).all())
        e_now, e0 = self._budget(tot)
        return {
            "nonfinite_events": 0 if finite and self.record.get("health_error") is None else 1,
            "min_density": float(p.rho[:n].min()) if n else None,
            "min_internal_energy": float(p.eint[:n].min()) if n else None,
            "energy_error": abs(e_now - e0) / abs(e0) if e0 else None,
            # Momentum is conserved only without an external field and without particles entering or leaving.
            "momentum_error": float(np.linalg.norm(tot["momentum"] - self._baseline["momentum"])) / scale
            if self._baseline and sim.binary is None and not sim.effects else None,
            "rejected_steps": int(sim.rejected_steps),
            "min_dt": float(sim.min_dt) if np.isfinite(sim.min_dt) else None,
            "merged_pairs": sum(int(getattr(e, "merged", 0)) for e in sim.effects),
        }

    def _install_signal_handlers(self):
        def handler(signum, _frame):
            self._stop_signal = signal.Signals(signum).name

        old = {}
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                old[sig] = signal.signal(sig, handler)
            except ValueError:  # not the main thread (e.g. a runner thread)
                pass
        return old

    @staticmethod
    def _restore_signal_handlers(old):
        for sig, h in old.items():
            signal.signal(sig, h)


def _loop_json(loop: dict, name: str, absent):
    """A JSON field of a checkpoint's loop state; ``absent`` for a checkpoint older than the field."""
    return json.loads(bytes(loop[name]).decode()) if name in loop else absent


def run_scene(path, out, overrides=(), resume=False, stop_after_steps=None, force=False, allow_large=False,
              announce=None) -> dict:
    """Load, validate and run a scene file; returns the record (``Run`` for the arguments)."""
    scene = scene_mod.load_scene(path, overrides)
    return Run(scene, out, resume=resume, stop_after_steps=stop_after_steps, force=force, allow_large=allow_large,
               announce=announce).execute()
