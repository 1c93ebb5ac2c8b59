"""Checkpoints: the full state of a run, rotated so that a failed write never loses the last one.

A checkpoint holds every live particle array, the clock and counters, the run loop's
position (next snapshot, rates rows) and the resolved scene it belongs to, with a SHA-256 of
all of it (``sha256``). Writing goes to a temporary file that is flushed to disk and read back
and validated (``verify``); then the current checkpoint becomes ``checkpoint.prev.h5`` — only
if it validates itself: a damaged current checkpoint is dropped instead, so that rotation never
pushes a good checkpoint out for an unvalidated one — and the new one takes its name. A crash at
any moment leaves at least one complete checkpoint; ``load_latest`` takes the newest one that
opens and validates, so a checkpoint damaged after the fact (truncated by a full disk, a flipped
byte inside a still valid HDF5 file, a counter out of range) falls back to its predecessor with a
warning. Validation is: the checksum; every particle array of length n; the run's own health
rule on the state (finite positions and velocities, positive finite density, energy and h,
``lmcb.engine.health.first_violation``); finite predictors and positive masses; unique ids below
``next_id``; finite clock values, non-negative counters; rates rows of five finite columns in
time order, none after the checkpoint's time; and the caller's checks (``check``: the time within
the scene's, the next snapshot within its list). Restoring every array exactly makes a resumed
run bit-identical to an uninterrupted one (``tests/test_restart.py``).

A checkpoint resumes only the scene it was written by, unless the caller's ``accepts`` admits
the difference (``lmcb.engine.scene.resumable_changes``: a change of the time integration, of
t_end or of the description). The block-step fields (``PER_CYCLE``) are set afresh at every cycle's start, and a checkpoint is
always written between cycles: a checkpoint of the global step resumes with block steps.
"""
from __future__ import annotations

import hashlib
import json
import logging
import os
from pathlib import Path

import h5py
import numpy as np

from lmcb.engine.atomic import fsync_directory, io_error, write_hdf5_file
from lmcb.engine.particles import DERIVED_FIELDS

log = logging.getLogger("lmcb.checkpoint")

CURRENT = "checkpoint.h5"
PREVIOUS = "checkpoint.prev.h5"
#: 2: with the ``sha256`` attribute. Version 1 (before it) is still read, validated without a checksum.
FORMAT_VERSION = 2
READABLE_VERSIONS = (1, 2)
#: Particle fields a checkpoint need not hold: set for every particle when a block-step cycle starts.
PER_CYCLE = frozenset({"tick_start", "tick_end", "level"})
#: Key of the loop state ``load_latest`` returns: the derived arrays (``Particles.DERIVED_FIELDS``)
#: the checkpoint lacks, written before the code derived them. Every particle was evaluated at the
#: state a checkpoint holds (it is written between cycles), so one evaluation of that state gives
#: them, and the stored derivatives again (``Run`` does so and says it in the log).
ABSENT_DERIVED = "absent_derived"
#: Fields that must be finite besides those of the health rule (predictors, the AV coefficient).
FINITE_FIELDS = ("vpred", "epred", "rhopred", "alpha", "alphapred", "mass")
JSON_LOOP_FIELDS = ("accounting", "integration_changes", "legs")

#: Checkpoints this process validated, by path: (device, inode, size, mtime) when it did. A file
#: whose stat still matches needs no second reading before rotation.
_VERIFIED: dict = {}


class CheckpointError(RuntimeError):
    """No usable checkpoint (missing, corrupt, or of another scene)."""


def _digest(n: int, next_id: int, scene_yaml: str, arrays: dict, clock: dict, loop: dict) -> str:
    """SHA-256 of a checkpoint's content, the same from the arrays written and from those read."""
    h = hashlib.sha256()
    h.update(f"n={int(n)};next_id={int(next_id)};".encode())
    h.update(scene_yaml.encode())
    for group, values in (("particles", arrays), ("clock", clock), ("loop", loop)):
        for key in sorted(values):
            a = np.ascontiguousarray(np.asarray(values[key]))
            h.update(f"|{group}/{key}:{a.dtype.str}:{a.shape}|".encode())
            h.update(a.tobytes())
    return h.hexdigest()


def save(directory: Path, particles, clock: dict, loop_state: dict, scene_yaml: str, check=None) -> Path:
    """Write a checkpoint atomically, validate it, and rotate the previous one (if it validates).

    Raises ``OSError`` naming the checkpoint (a full disk: the previous checkpoints are left as
    they were) or ``CheckpointError`` when the state written does not validate (nothing rotated).
    """
    directory = Path(directory)
    current, previous = directory / CURRENT, directory / PREVIOUS
    tmp = directory / f".{CURRENT}.tmp-{os.getpid()}"
    n = particles.n
    arrays = {name: getattr(particles, name)[:n] for name in particles.fields}
    loop = {key: np.asarray(value) for key, value in loop_state.items()}
    digest = _digest(n, particles.next_id, scene_yaml, arrays, clock, loop)

    def fill(f):
        f.attrs["format_version"] = FORMAT_VERSION
        f.attrs["scene_yaml"] = scene_yaml
        f.attrs["n"] = n
        f.attrs["next_id"] = particles.next_id
        f.attrs["sha256"] = digest
        group = f.create_group("particles")
        for name, values in arrays.items():
            group.create_dataset(name, data=values)
        clock_group = f.create_group("clock")
        for key, value in clock.items():
            clock_group.attrs[key] = value
        loop_group = f.create_group("loop")
        for key, value in loop.items():
            loop_group.create_dataset(key, data=value)

    try:
        tmp.unlink(missing_ok=True)  # a crashed run's of the same pid
        write_hdf5_file(tmp, fill)  # built in memory, written with plain I/O: a full disk is one OSError
        verify(tmp, check)  # read back whole before it may rotate anything
        if current.exists():
            if _validates(current, check):
                os.replace(current, previous)
            else:
                log.warning("%s does not validate: replaced without being kept (%s stays)", current, PREVIOUS)
        os.replace(tmp, current)
        _remember(current)
        fsync_directory(directory)
    except OSError as exc:
        raise io_error(exc, current) from exc
    finally:
        tmp.unlink(missing_ok=True)
    return current


def restamp(path: Path) -> None:
    """Recompute the checksum of a checkpoint edited on purpose (benchmarks/bench_block_steps.py
    continues a run under another scene): without it the edit reads as damage."""
    with h5py.File(path, "r+") as f:
        arrays = {name: f["particles"][name][...] for name in f["particles"]}
        clock = {key: f["clock"].attrs[key] for key in f["clock"].attrs}
        loop = {key: f["loop"][key][...] for key in f["loop"]}
        f.attrs["sha256"] = _digest(int(f.attrs["n"]), int(f.attrs["next_id"]), f.attrs["scene_yaml"], arrays,
                                    clock, loop)
        f.attrs["format_version"] = FORMAT_VERSION


def _stat_key(path: Path):
    st = os.stat(path)
    return (st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns)


def _remember(path: Path) -> None:
    try:
        _VERIFIED[str(Path(path).absolute())] = _stat_key(path)
    except OSError:
        pass


def _validates(path: Path, check=None) -> bool:
    """Whether ``path`` is a checkpoint that validates (from the cache when its stat is unchanged)."""
    try:
        if _VERIFIED.get(str(Path(path).absolute())) == _stat_key(path):
            return True
        verify(path, check)
        return True
    except Exception:  # noqa: BLE001  (any failure to read or validate: not a good checkpoint)
        return False


def _contents(f, path: Path):
    """Header, arrays, clock and loop of an open checkpoint, checksum verified."""
    version = int(f.attrs.get("format_version", -1))
    if version not in READABLE_VERSIONS:
        raise CheckpointError(f"{path}: unknown checkpoint format {f.attrs.get('format_version')!r}")
    n = int(f.attrs["n"])
    next_id = int(f.attrs["next_id"])
    scene_yaml = f.attrs["scene_yaml"]
    arrays = {name: f["particles"][name][...] for name in f["particles"]}
    clock = {key: f["clock"].attrs[key] for key in f["clock"].attrs}
    loop = {key: f["loop"][key][...] for key in f["loop"]}
    if version >= 2:
        stored = f.attrs.get("sha256")
        if stored is None or _digest(n, next_id, scene_yaml, arrays, clock, loop) != stored:
            raise CheckpointError(f"{path}: checksum mismatch (its data changed after it was written)")
    return n, next_id, scene_yaml, arrays, clock, loop


def _check_state(path: Path, n: int, next_id: int, arrays: dict, clock: dict, loop: dict, check=None) -> None:
    """The invariants of the module's docstring; ``CheckpointError`` naming the first one broken."""
    from lmcb.engine.health import VIOLATIONS, first_violation

    def bad(what):
        raise CheckpointError(f"{path}: {what}")

    if n < 0:
        bad(f"n = {n}")
    if any(a.shape[:1] != (n,) for a in arrays.values()):
        bad(f"particle arrays disagree with n = {n}")
    if {"pos", "vel", "rho", "eint", "h"} <= set(arrays) and n:
        i, code = first_violation(arrays["pos"], arrays["vel"], arrays["rho"], arrays["eint"], arrays["h"], n)
        if code:
            bad(f"particle {i}: {VIOLATIONS[code]}")
    for name in FINITE_FIELDS:
        if name in arrays and arrays[name].size and not np.isfinite(arrays[name]).all():
            bad(f"{name} is not finite")
    if "mass" in arrays and n and not (arrays["mass"] > 0).all():
        bad("mass is not positive")
    if "ids" in arrays and n:
        ids = arrays["ids"]
        if ids.min() < 0 or ids.max() >= next_id or np.unique(ids).size != n:
            bad(f"particle ids are not unique and below next_id = {next_id}")
    for key, value in clock.items():
        v = np.asarray(value)
        if v.dtype.kind in "fi" and key != "min_dt" and not np.isfinite(v).all():
            bad(f"clock {key} = {value!r} is not finite")
    for key in ("step", "particle_steps", "rejected_steps"):
        if key in clock and int(clock[key]) < 0:
            bad(f"clock {key} = {clock[key]!r} is negative")
    if "next_snapshot" in loop and int(loop["next_snapshot"]) < 0:
        bad(f"next_snapshot = {int(loop['next_snapshot'])} is negative")
    if "rates" in loop:
        rates = np.asarray(loop["rates"])
        if rates.ndim != 2 or rates.shape[1] != 5 or not np.isfinite(rates).all():
            bad(f"rates rows of shape {rates.shape} (five finite columns expected)")
        if rates.shape[0] and (np.any(np.diff(rates[:, 0]) < 0) or np.any(rates[:, 1:] < 0)
                               or ("t" in clock and rates[-1, 0] > float(clock["t"]) + 1e-9 * max(1.0, abs(float(clock["t"]))))):
            bad("rates rows out of time order, negative or after the checkpoint's time")
    if "momentum0" in loop and not np.isfinite(np.asarray(loop["momentum0"], dtype=float)).all():
        bad("momentum0 is not finite")
    for key in JSON_LOOP_FIELDS:
        if key in loop:
            try:
                json.loads(bytes(loop[key]).decode())
            except (ValueError, UnicodeDecodeError, TypeError):
                bad(f"loop {key} is not JSON")
    if check is not None:
        problem = check(clock, loop)
        if problem:
            bad(problem)


def verify(path: Path, check=None) -> None:
    """Read ``path`` whole and validate it (checksum and invariants); ``CheckpointError`` if it does not."""
    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            n, next_id, _, arrays, clock, loop = _contents(f, path)
    except CheckpointError:
        raise
    except Exception as exc:  # noqa: BLE001  (h5py raises OSError, KeyError, ValueError, RuntimeError...)
        raise CheckpointError(f"{path}: corrupt ({exc.__class__.__name__}: {exc})") from None
    _check_state(path, n, next_id, arrays, clock, loop, check)
    _remember(path)


def _read(path: Path, particles, scene_yaml: str, accepts, check=None):
    try:
        with h5py.File(path, "r") as f:
            n, next_id, stored, arrays, clock, loop = _contents(f, path)
    except CheckpointError:
        raise
    except Exception as exc:  # noqa: BLE001
        raise CheckpointError(f"{path}: corrupt ({exc.__class__.__name__}: {exc})") from None
    changes = [] if stored == scene_yaml else (accepts(stored, scene_yaml) if accepts else None)
    if changes is None:
        raise CheckpointError(f"{path} belongs to a different scene configuration than the one given; "
                              "resume with the scene (and --set overrides) the run started with")
    missing = [name for name in particles.fields if name not in arrays and name not in PER_CYCLE]
    lacking = [name for name in missing if name not in DERIVED_FIELDS]
    if lacking:
        raise CheckpointError(f"{path} lacks particle arrays {lacking}")
    _check_state(path, n, next_id, arrays, clock, loop, check)
    _remember(path)
    arrays = {name: a for name, a in arrays.items() if name in particles.fields}
    # A derived array a later version added (e.g. vrate): the caller evaluates the state again.
    loop[ABSENT_DERIVED] = [name for name in missing if name in DERIVED_FIELDS]
    return n, next_id, arrays, clock, loop, changes


def load_latest(directory: Path, particles, scene_yaml: str, accepts=None, check=None, warn: bool = True):
    """Restore the newest valid checkpoint into ``particles``; returns (clock, loop_state, path, changes).

    ``accepts(stored_yaml, scene_yaml)`` returns the admitted differences of a checkpoint of
    another scene (a list, recorded by the caller) or None to refuse it; ``changes`` is [] for
    a checkpoint of the same scene. ``check(clock, loop)`` returns a problem of the caller's
    (a string) or None. With ``warn``, falling back to the previous checkpoint logs a warning.

    Raises ``CheckpointError`` naming every file tried and why it was refused.
    """
    directory = Path(directory)
    problems = []
    for name in (CURRENT, PREVIOUS):
        path = directory / name
        if not path.exists():
            problems.append(f"{path}: missing")
            continue
        try:
            n, next_id, arrays, clock, loop, changes = _read(path, particles, scene_yaml, accepts, check)
        except CheckpointError as exc:
            problems.append(str(exc))
            if "different scene" in str(exc):
                break  # an older checkpoint of the same directory is of the same (other) scene
            continue
        if problems and warn and name == PREVIOUS:
            log.warning("%s is unusable (%s); resuming from %s", CURRENT, "; ".join(problems), PREVIOUS)
        if n > particles.capacity:
            particles._grow(n)
        particles.n = n
        particles.next_id = next_id
        for key, value in arrays.items():
            getattr(particles, key)[:n] = value
        return clock, loop, path, changes
    raise CheckpointError("no usable checkpoint to resume from: " + "; ".join(problems))


def exists(directory: Path) -> bool:
    directory = Path(directory)
    return (directory / CURRENT).exists() or (directory / PREVIOUS).exists()
