"""Checkpoints: the full state of a run, rotated so that a failed write never loses the last one.

A checkpoint holds every live particle array, the clock and counters, the run loop's
position (next snapshot, rates rows) and the resolved scene it belongs to. Writing goes to
a temporary file that is flushed to disk, then the current checkpoint becomes
``checkpoint.prev.h5`` and the new one takes its name. A crash at any moment leaves at
least one complete checkpoint; ``load_latest`` takes the newest one that opens and checks
out, so a checkpoint corrupted after the fact (truncated by a full disk, say) falls back to
its predecessor. Restoring every array exactly makes a resumed run bit-identical to an
uninterrupted one (``tests/test_restart.py``).

A checkpoint resumes only the scene it was written by, unless the caller's ``accepts`` admits
the difference (``lmcb.engine.scene.resumable_changes``: a change of the time integration). The
block-step fields (``PER_CYCLE``) are set afresh at every cycle's start, and a checkpoint is
always written between cycles: a checkpoint of the global step resumes with block steps.
"""
from __future__ import annotations

import os
from pathlib import Path

import h5py
import numpy as np

CURRENT = "checkpoint.h5"
PREVIOUS = "checkpoint.prev.h5"
FORMAT_VERSION = 1
#: Particle fields a checkpoint need not hold: set for every particle when a block-step cycle starts.
PER_CYCLE = frozenset({"tick_start", "tick_end", "level"})


class CheckpointError(RuntimeError):
    """No usable checkpoint (missing, corrupt, or of another scene)."""


def save(directory: Path, particles, clock: dict, loop_state: dict, scene_yaml: str) -> Path:
    """Write a checkpoint atomically and rotate the previous one."""
    directory = Path(directory)
    tmp = directory / f".{CURRENT}.tmp-{os.getpid()}"
    try:
        with h5py.File(tmp, "w") as f:
            f.attrs["format_version"] = FORMAT_VERSION
            f.attrs["scene_yaml"] = scene_yaml
            f.attrs["n"] = particles.n
            f.attrs["next_id"] = particles.next_id
            group = f.create_group("particles")
            for name in particles.fields:
                group.create_dataset(name, data=getattr(particles, name)[: particles.n])
            clock_group = f.create_group("clock")
            for key, value in clock.items():
                clock_group.attrs[key] = value
            loop = f.create_group("loop")
            for key, value in loop_state.items():
                loop.create_dataset(key, data=np.asarray(value))
            f.flush()
            os.fsync(f.id.get_vfd_handle())
        current = directory / CURRENT
        if current.exists():
            os.replace(current, directory / PREVIOUS)
        os.replace(tmp, current)
    finally:
        if tmp.exists():
            tmp.unlink()
    return directory / CURRENT


def _read(path: Path, particles, scene_yaml: str, accepts):
    with h5py.File(path, "r") as f:
        if int(f.attrs.get("format_version", -1)) != FORMAT_VERSION:
            raise CheckpointError(f"{path}: unknown checkpoint format {f.attrs.get('format_version')!r}")
        stored = f.attrs["scene_yaml"]
        changes = [] if stored == scene_yaml else (accepts(stored, scene_yaml) if accepts else None)
        if changes is None:
            raise CheckpointError(f"{path} belongs to a different scene configuration than the one given; "
                                  "resume with the scene (and --set overrides) the run started with")
        n = int(f.attrs["n"])
        group = f["particles"]
        missing = [name for name in particles.fields if name not in group and name not in PER_CYCLE]
        if missing:
            raise CheckpointError(f"{path} lacks particle arrays {missing}")
        arrays = {name: group[name][...] for name in particles.fields if name in group}
        if any(a.shape[0] != n for a in arrays.values()):
            raise CheckpointError(f"{path}: particle arrays disagree with n = {n}")
        clock = {key: f["clock"].attrs[key] for key in f["clock"].attrs}
        loop = {key: f["loop"][key][...] for key in f["loop"]}
        return n, int(f.attrs["next_id"]), arrays, clock, loop, changes


def load_latest(directory: Path, particles, scene_yaml: str, accepts=None):
    """Restore the newest valid checkpoint into ``particles``; returns (clock, loop_state, path, changes).

    ``accepts(stored_yaml, scene_yaml)`` returns the admitted differences of a checkpoint of
    another scene (a list, recorded by the caller) or None to refuse it; ``changes`` is [] for
    a checkpoint of the same scene.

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
            n, next_id, arrays, clock, loop, changes = _read(path, particles, scene_yaml, accepts)
        except CheckpointError as exc:
            problems.append(str(exc))
            if "different scene" in str(exc):
                break  # an older checkpoint of the same directory is of the same (other) scene
            continue
        except (OSError, KeyError, ValueError) as exc:
            problems.append(f"{path}: corrupt ({exc.__class__.__name__}: {exc})")
            continue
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
