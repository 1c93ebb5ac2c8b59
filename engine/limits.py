"""Resource bounds of a scene, checked before a run allocates or writes anything.

A valid scene can still ask for more than a machine has: ``output.dt_snapshot = 1e-300`` implies
1e300 output times (the run's event list alone filled 23 GB), ``initial_conditions.n_side = 10^5``
a lattice of 10^15 particles, ``injection.delta = 1e-7`` a cone of 10^18 native sites. ``check``
estimates, from the resolved scene alone, what the run implies and refuses it with one message
naming the key when an estimate passes one of the limits below; ``lmcb run --allow-large``
(``Run(allow_large=True)``) skips the check.

What is bounded (and what is not): the snapshots and rates rows the scene's times imply; the
particle arrays' initial size, from the initial conditions (the rows a generator allocates,
``lmcb.engine.ics.particle_count``) plus one injection of every native site of the L1 cone
(``lmcb.engine.injection.site_count``): how many particles the stream adds over the run
(sites x steps) depends on the flow and is not bounded; the disk the snapshots, checkpoints and
rates of the initial particle number take, against ``MAX_DISK_BYTES`` and the free space of the
output's file system (a fresh start only: a resumed run has written part of it already).
"""
from __future__ import annotations

import math
import shutil
from pathlib import Path

from lmcb.engine.scene import SceneError

#: Snapshots a run may write: (t_end - t_start) / dt_snapshot + 1 (the paper's longest run: 151).
MAX_SNAPSHOTS = 10_000
#: Rows of rates.csv: (t_end - t_start) / dt_rates + 1 (paper: 1,501). rates.csv is rewritten whole at
#: every row, so the bytes written grow with the square of the rows: 20,000 rows write ~8 GB in all.
MAX_RATE_ROWS = 20_000
#: Native sites of the L1 cone (paper: a few dozen; each one is tested against the particles every step).
MAX_INJECTION_SITES = 100_000
#: Memory of the particle arrays at the start [bytes]: 8 GiB, a third of the 24 GB machine the project
#: runs on, is ~5 million particles.
MAX_MEMORY_BYTES = 8 * 2**30
#: Disk a run's outputs may take [bytes].
MAX_DISK_BYTES = 200 * 2**30
#: Bytes a particle costs beyond its own arrays: the scratch rows of a permutation, the neighbour
#: lists and the temporaries of a step (measured: a 3D Sedov lattice of 262,144 particles peaked at
#: ~1,200 bytes per particle, ~230 of them its arrays).
OVERHEAD_BYTES_PER_PARTICLE = 1_000
#: Bytes of one particle in a snapshot (ids, position, velocity, mass, density, energy, h, pressure,
#: neighbour count, div v, alpha).
SNAPSHOT_BYTES_PER_PARTICLE = 116

HINT = "pass --allow-large to run it anyway"


class LimitError(SceneError):
    """A scene beyond one of the resource bounds; the message names the key and the limit."""


def _gb(nbytes: float) -> str:
    return f"{nbytes / 1e9:.3g} GB"


def _times(t: dict, dt: float) -> float:
    """Output times from t_start to t_end every dt, both ends included (``Run._event_times``)."""
    q = (float(t["t_end"]) - float(t["t_start"])) / float(dt)
    return float(math.ceil(q - 1e-9) + 1) if math.isfinite(q) else math.inf


def estimate(scene: dict, effects=()) -> dict:
    """What a resolved scene implies: snapshots, rate rows, initial particles, injection sites,
    memory and disk [bytes]. ``effects`` are the run's particle effects (``Physics.effects()``)."""
    from lmcb.engine.ics import particle_count
    from lmcb.engine.injection import full_opening, site_count
    from lmcb.engine.particles import FIELDS, OPTIONAL_FIELDS

    t, o = scene["time"], scene["output"]
    dim = scene["dimension"]
    sites = 0.0
    inj = scene.get("injection")
    if inj is not None and inj.get("enabled", True) and "binary" in scene:
        sites = site_count(inj["delta"], full_opening(inj["opening_rad"], inj["opening_measure"]), inj["height"], dim)
    n0 = particle_count(scene["initial_conditions"], dim)
    effects = frozenset(effects)
    field_bytes = sum(dtype(0).itemsize * comps for name, (dtype, comps, _) in FIELDS.items()
                      if name not in OPTIONAL_FIELDS or OPTIONAL_FIELDS[name] in effects)
    snapshots, rate_rows = _times(t, o["dt_snapshot"]), _times(t, o["dt_rates"])
    rows = n0 + sites
    return {"snapshots": snapshots, "rate_rows": rate_rows, "particles": n0, "injection_sites": sites,
            "memory_bytes": rows * (field_bytes + OVERHEAD_BYTES_PER_PARTICLE),
            # snapshots of the initial number, a checkpoint, its predecessor and one being written
            "disk_bytes": snapshots * n0 * SNAPSHOT_BYTES_PER_PARTICLE + 3 * rows * field_bytes + rate_rows * 40}


def _free_bytes(out) -> float | None:
    """Free space of the file system that holds ``out`` (its nearest existing ancestor)."""
    path = Path(out).absolute()
    for candidate in (path, *path.parents):
        if candidate.exists():
            try:
                return float(shutil.disk_usage(candidate).free)
            except OSError:
                return None
    return None


def check(scene: dict, effects=(), out=None) -> dict:
    """Refuse (``LimitError``) a scene beyond a bound; returns the estimate. With ``out``, the disk
    estimate is also held against the free space where the run will write."""
    est = estimate(scene, effects)
    t, o = scene["time"], scene["output"]
    span = f"time.t_start = {t['t_start']!r} to time.t_end = {t['t_end']!r}"
    if est["snapshots"] > MAX_SNAPSHOTS:
        raise LimitError(f"output.dt_snapshot: {o['dt_snapshot']!r} implies {est['snapshots']:.3g} snapshots from "
                         f"{span} (limit {MAX_SNAPSHOTS}, lmcb.engine.limits.MAX_SNAPSHOTS); raise "
                         f"output.dt_snapshot or {HINT}")
    if est["rate_rows"] > MAX_RATE_ROWS:
        raise LimitError(f"output.dt_rates: {o['dt_rates']!r} implies {est['rate_rows']:.3g} rows of rates.csv from "
                         f"{span} (limit {MAX_RATE_ROWS}, lmcb.engine.limits.MAX_RATE_ROWS); raise output.dt_rates "
                         f"or {HINT}")
    if est["injection_sites"] > MAX_INJECTION_SITES:
        inj = scene["injection"]
        raise LimitError(f"injection.delta: {inj['delta']!r} fills the L1 cone (injection.height = {inj['height']!r}) "
                         f"with ~{est['injection_sites']:.3g} native sites (limit {MAX_INJECTION_SITES}, "
                         f"lmcb.engine.limits.MAX_INJECTION_SITES); raise injection.delta or {HINT}")
    if est["memory_bytes"] > MAX_MEMORY_BYTES:
        ic = scene["initial_conditions"]
        keys = [k for k in ("n_side", "n_per_length", "n", "spacing", "lattice_n", "pos") if k in ic]
        key = f"initial_conditions.{keys[0]}" if keys else "initial_conditions"
        raise LimitError(f"{key}: the initial conditions hold ~{est['particles']:.3g} particles, ~"
                         f"{_gb(est['memory_bytes'])} of particle arrays (limit {_gb(MAX_MEMORY_BYTES)}, "
                         f"lmcb.engine.limits.MAX_MEMORY_BYTES); use fewer particles or {HINT}")
    if est["disk_bytes"] > MAX_DISK_BYTES:
        raise LimitError(f"output.dt_snapshot: {est['snapshots']:.3g} snapshots of {est['particles']:.3g} particles "
                         f"take ~{_gb(est['disk_bytes'])} of disk (limit {_gb(MAX_DISK_BYTES)}, "
                         f"lmcb.engine.limits.MAX_DISK_BYTES); raise output.dt_snapshot or {HINT}")
    free = _free_bytes(out) if out is not None else None
    if free is not None and est["disk_bytes"] > free:
        raise LimitError(f"output.dt_snapshot: {est['snapshots']:.3g} snapshots of {est['particles']:.3g} particles "
                         f"take ~{_gb(est['disk_bytes'])} of disk, more than the {_gb(free)} free where {out} is; "
                         f"free some space, raise output.dt_snapshot or {HINT}")
    for key in ("snapshots", "rate_rows", "particles", "injection_sites"):
        if not math.isfinite(est[key]):  # only a value the schema should have refused gets here
            raise LimitError(f"{key}: the scene implies a non-finite count; {HINT}")
    return est
