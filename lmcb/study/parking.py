"""Runs in progress, parked in the repository: a long run carried from one machine to the next.

A paper-resolution case runs for hours to days; the machine it runs on may not be the one it
finishes on. ``lmcb record park`` keeps what resuming it needs, and nothing more, in
``results-in-progress/<profile>/<case_id>/``:

    checkpoint.h5          the run's latest checkpoint (particles, clock, rates, legs, accounting)
    scene.yaml             the resolved scene it runs (the checkpoint must match it to resume)
    profiles.partial.nc    the time series of its snapshots so far (``analysis.reduce.reduce_partial``):
                           the snapshots themselves are far too large to ship
    history.log            the run's log across its legs, when it has one

with a manifest of each file's sha256 and the run's time reached. ``lmcb record unpark`` copies
them into a run directory, and ``lmcb run --resume`` (or the workflow's ``run_case``) goes on from
the checkpoint; the final reduction puts the parked time series before the new snapshots'.

    lmcb record park RUN_DIR --as paper/<case_id>        park (replaces an earlier parking of it)
    lmcb record unpark paper/<case_id> --out RUN_DIR     resume it there
    lmcb record parked                                    what is parked, and how far each has got

A run that completes is recorded (``lmcb record add``) and its parking removed (``--unpark``).
"""
from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

from lmcb.engine import checkpoint
from lmcb.study.record import RecordError, _safe_name, _write_manifest, read_manifest, sha256

ROOT = "results-in-progress"
#: What a parking holds (``profiles.partial.nc`` is written, the others copied).
FILES = ("checkpoint.h5", "scene.yaml", "profiles.partial.nc", "history.log")


def _checkpoint_time(path: Path) -> float:
    import h5py

    with h5py.File(path, "r") as f:
        return float(f["clock"].attrs["t"]) if "clock" in f and "t" in f["clock"].attrs else float("nan")


def resumes_as(name: str, scene_yaml: str, root=ROOT) -> str | None:
    """None when the parking ``name`` resumes as a run of ``scene_yaml``: its scene is that one but
    for the keys a resume may change (``lmcb.engine.scene.RESUMABLE_KEYS``: the end time, the block
    levels, the viscous step factor, recorded as the run's ``integration_changes``) and it has not passed the new end time;
    else why not, in words."""
    from lmcb.engine import scene as scene_mod

    where = Path(root) / _safe_name(name)
    if not (where / "scene.yaml").is_file() or not (where / "checkpoint.h5").is_file():
        return "not a complete parking (no scene.yaml or checkpoint.h5)"
    try:
        changes = scene_mod.resumable_changes((where / "scene.yaml").read_text(), scene_yaml)
    except scene_mod.SceneError as exc:
        return f"the job's scene is not valid ({exc})"
    if changes is None:
        return "parked with another scene"
    t_end = scene_mod.validate(scene_mod.load_yaml(scene_yaml))["time"]["t_end"]
    t = _checkpoint_time(where / "checkpoint.h5")
    if not t <= t_end * (1 + 1e-12):
        return f"parked at t = {t:.6g}, past the scene's t_end = {t_end:.6g}"
    return None


def park(run_dir, name: str, root=ROOT) -> dict:
    """Park the unfinished run in ``run_dir`` as ``name``; returns its manifest entry."""
    from lmcb.analysis.reduce import PARTIAL, reduce_partial, write_dataset

    run_dir, root, name = Path(run_dir), Path(root), _safe_name(name)
    if not (run_dir / checkpoint.CURRENT).is_file():
        raise RecordError(f"{run_dir}: no {checkpoint.CURRENT} to park (has the run written a checkpoint?)")
    if not (run_dir / "scene.yaml").is_file():
        raise RecordError(f"{run_dir}: no scene.yaml beside its checkpoint (not a run directory of `lmcb run`)")
    if (run_dir / "record.json").is_file() and json.loads((run_dir / "record.json").read_text()).get("status") == "completed":
        raise RecordError(f"{run_dir}: the run has completed; record it (`lmcb record add`) instead of parking it")
    dest = root / name
    tmp = dest.with_name(dest.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    try:
        # The checkpoint first: the time series written after it may run ahead of it (snapshots past
        # its time are written again on resume, and the reduction then takes the snapshots' values).
        shutil.copy2(run_dir / checkpoint.CURRENT, tmp / "checkpoint.h5")
        shutil.copy2(run_dir / "scene.yaml", tmp / "scene.yaml")
        if (run_dir / "history.log").is_file():
            shutil.copy2(run_dir / "history.log", tmp / "history.log")
        write_dataset(reduce_partial(run_dir), tmp / PARTIAL)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)  # an earlier parking of the run stays as it was
        raise
    t = _checkpoint_time(tmp / "checkpoint.h5")
    shutil.rmtree(dest, ignore_errors=True)
    tmp.replace(dest)
    entry = {"t": t, "parked": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
             "files": {f: {"sha256": sha256(dest / f), "bytes": (dest / f).stat().st_size}
                       for f in FILES if (dest / f).is_file()}}
    manifest = read_manifest(root)
    manifest["runs"][name] = entry
    _write_manifest(root, manifest)
    return entry


def unpark(name: str, out, root=ROOT) -> float:
    """Copy the parked run ``name`` into the run directory ``out``, ready for ``lmcb run --resume``;
    returns the time it resumes from. Refuses a directory whose own checkpoint is further on."""
    root, out = Path(root), Path(out)
    entry = read_manifest(root)["runs"].get(name)
    if entry is None:
        raise RecordError(f"{name}: not parked in {root / MANIFEST}")
    for f, meta in entry["files"].items():
        if sha256(root / name / f) != meta["sha256"]:
            raise RecordError(f"{root / name / f}: sha256 differs from the manifest")
    if (out / checkpoint.CURRENT).is_file():
        t_here = _checkpoint_time(out / checkpoint.CURRENT)
        if t_here >= entry["t"]:
            raise RecordError(f"{out}: its own checkpoint (t = {t_here:.6g}) is not behind the parked one "
                              f"(t = {entry['t']:.6g}); resume it as it is")
    out.mkdir(parents=True, exist_ok=True)
    for f in entry["files"]:
        tmp = out / (f + ".tmp")
        shutil.copy2(root / name / f, tmp)
        tmp.replace(out / f)
    return float(entry["t"])


def remove(name: str, root=ROOT) -> bool:
    """Drop a parking (its run completed and was recorded); whether there was one."""
    root = Path(root)
    manifest = read_manifest(root)
    if manifest["runs"].pop(name, None) is None:
        return False
    shutil.rmtree(root / name, ignore_errors=True)
    _write_manifest(root, manifest)
    return True
