"""Results of record: the reduced outputs of long runs, shipped in the repository.

A run at the paper's resolution takes from half an hour to days; what a later reader needs of it
is small: its profile dataset (``profiles.nc``), ``rates.csv``, ``record.json`` and the scene it
ran. ``results-of-record/`` keeps exactly these, one folder per run, named as in ``results/``
(``paper/<case_id>``, ``calibration/<reading>/<case_id>``), and a manifest with each file's
sha256 and each run's code version, host, dates and wall time:

    lmcb record add results/paper/<case> --as paper/<case>     copy a run in (replaces its entry)
    lmcb record check                                          every file present, every sha256 equal
    lmcb record list

The workflow restores a recorded run into ``results/`` instead of running it (``from_record``,
on by default for every profile but smoke, and for the calibration), so its figures, tables and claims are
rebuilt in minutes; rerunning one case replaces its entry (``lmcb compare`` against the record
says what changed).
"""
from __future__ import annotations

import hashlib
import json
import shutil
import time
from pathlib import Path

from lmcb.engine.atomic import write_text_atomic

#: The files a recorded run keeps (``scene.yaml``: the resolved scene, what ``lmcb run`` wrote).
FILES = ("profiles.nc", "rates.csv", "record.json", "scene.yaml")
MANIFEST = "manifest.json"


class RecordError(ValueError):
    """A run that cannot be recorded, or a record that does not check, naming the file."""


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def read_manifest(root) -> dict:
    path = Path(root) / MANIFEST
    return json.loads(path.read_text()) if path.is_file() else {"runs": {}}


def _write_manifest(root: Path, manifest: dict) -> None:
    manifest["runs"] = dict(sorted(manifest["runs"].items()))
    write_text_atomic(root / MANIFEST, json.dumps(manifest, indent=1) + "\n")


def _safe_name(name: str) -> str:
    parts = Path(name).parts
    if not parts or Path(name).is_absolute() or any(p in ("..", ".") for p in parts):
        raise RecordError(f"--as {name!r}: a relative folder name without '..', e.g. paper/<case_id>")
    return "/".join(parts)


def add(run_dir, name: str, root) -> dict:
    """Copy a completed, reduced run into the record as ``name``; returns its manifest entry."""
    run_dir, root, name = Path(run_dir), Path(root), _safe_name(name)
    missing = [f for f in FILES if not (run_dir / f).is_file()]
    if missing:
        raise RecordError(f"{run_dir}: no {', '.join(missing)} (a run is recorded after `lmcb reduce`)")
    record = json.loads((run_dir / "record.json").read_text())
    if record.get("status") != "completed":
        raise RecordError(f"{run_dir}: status {record.get('status')!r}; only a completed run is recorded")
    dest = root / name
    tmp = dest.with_name(dest.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    for f in FILES:
        shutil.copy2(run_dir / f, tmp / f)
    shutil.rmtree(dest, ignore_errors=True)
    tmp.replace(dest)
    legs = record.get("legs") or []
    entry = {"case_id": record.get("case_id"), "code_version": record.get("code_version"),
             "code_versions": sorted({leg.get("code_version") for leg in legs if leg.get("code_version")}),
             "hosts": sorted({leg.get("host") for leg in legs if leg.get("host")} | {record.get("host")} - {None}),
             "started": legs[0].get("started") if legs else record.get("started"),
             "finished": record.get("finished"), "recorded": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
             "wall_s": record.get("wall_s"), "cpu_s": record.get("cpu_s"), "t_end": record.get("t_end"),
             "particle_steps": record.get("particle_steps"),
             "files": {f: {"sha256": sha256(dest / f), "bytes": (dest / f).stat().st_size} for f in FILES}}
    manifest = read_manifest(root)
    manifest["runs"][name] = entry
    _write_manifest(root, manifest)
    return entry


def check(root) -> list[str]:
    """Problems of the record (empty when every listed file is present with its sha256, and every
    run folder is listed)."""
    root = Path(root)
    manifest = read_manifest(root)
    problems = []
    for name, entry in manifest["runs"].items():
        for f, meta in entry["files"].items():
            path = root / name / f
            if not path.is_file():
                problems.append(f"{name}/{f}: missing")
            elif sha256(path) != meta["sha256"]:
                problems.append(f"{name}/{f}: sha256 differs from the manifest")
    listed = set(manifest["runs"])
    for rec in root.rglob("record.json"):
        name = rec.parent.relative_to(root).as_posix()
        if name not in listed:
            problems.append(f"{name}: not in {MANIFEST}")
    return problems


def recorded(root, prefix: str) -> list[str]:
    """The recorded runs under ``prefix`` (e.g. ``paper`` or ``calibration``), as names relative to it."""
    runs = read_manifest(root)["runs"]
    return sorted(n[len(prefix) + 1:] for n in runs if n.startswith(prefix + "/"))


def ran_scene(root, name: str, scene_yaml: str) -> bool:
    """Whether the recorded run ``name`` ran the scene ``scene_yaml``.

    Both are resolved by today's schema (defaults filled in, so a record written before a key with a
    default existed still matches) and compared without their ``description``. A record of a scene
    since edited (its case in the grid, the profile, a changed default) is not that case's result any
    more: the workflow reruns the case rather than restore it."""
    import yaml

    from lmcb.engine import scene as scene_mod

    path = Path(root) / name / "scene.yaml"
    if not path.is_file():
        return False
    try:
        ran, wanted = (scene_mod.validate(scene_mod.load_yaml(text)) for text in (path.read_text(), scene_yaml))
    except (scene_mod.SceneError, yaml.YAMLError):
        return False  # the recorded scene is not a valid scene today
    ran.pop("description", None)
    wanted.pop("description", None)
    return ran == wanted


def restore(root, name: str, dest) -> None:
    """Copy a recorded run's files into ``dest`` (a results folder), checking their sha256 first."""
    root, dest = Path(root), Path(dest)
    entry = read_manifest(root)["runs"].get(name)
    if entry is None:
        raise RecordError(f"{name}: not in {root / MANIFEST}")
    dest.mkdir(parents=True, exist_ok=True)
    for f, meta in entry["files"].items():
        src = root / name / f
        if sha256(src) != meta["sha256"]:
            raise RecordError(f"{src}: sha256 differs from the manifest (run `lmcb record check`)")
        tmp = dest / (f + ".tmp")
        shutil.copy2(src, tmp)
        tmp.replace(dest / f)
