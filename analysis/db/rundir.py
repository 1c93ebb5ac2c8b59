"""Reading a run directory (no database involved): everything one ingest writes, read and checked first.

``read_run_dir`` turns ``record.json``, ``rates.csv`` and ``profiles.nc`` into the ``runs`` row, the
metric values and the artefact rows of one run, raising ``RunDirError`` naming the file when anything
is missing or unreadable, so that a bad input fails before any transaction opens.
"""
from __future__ import annotations

import csv
import hashlib
import json
import logging
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path

from .errors import RunDirError
from .identity import canonical_json, parse_code_version, run_id_of

log = logging.getLogger(__name__)

STATUSES = ("completed", "failed", "interrupted", "running")
RATE_COLUMNS = ["time", "n_domain", "injected", "accreted", "lost"]
#: Disc diagnostics taken from ``profiles.nc`` (SPEC §8), each a data variable over ``time``.
PROFILE_METRICS = ("disc_n", "disc_radius", "disc_thickness", "torus_peak")
#: Standard files of a run directory and the artefact kind they are stored under.
RUN_FILES = {"record.json": "record", "rates.csv": "rates", "profiles.nc": "profiles"}


@dataclass
class RunBundle:
    """Everything one ingest writes, read and checked before any transaction opens."""

    run_id: str
    run: dict
    metrics: list[dict] = field(default_factory=list)
    artefacts: list[dict] = field(default_factory=list)


def read_run_dir(run_dir, profile: str, artefacts=()) -> RunBundle:
    """Read ``record.json``, ``rates.csv``, ``profiles.nc`` and hash the artefacts of a run directory.

    ``artefacts`` is an iterable of ``(path, kind)`` pairs or a mapping ``{path: kind}``. Raises
    ``RunDirError`` naming the file when anything is missing or unreadable, so that a bad input
    fails before the database is touched.
    """
    run_dir = Path(run_dir)
    if not isinstance(profile, str) or not profile:
        raise RunDirError(f"ingest of {run_dir}: a profile name is required (e.g. smoke, quick, paper)")
    if not run_dir.is_dir():
        raise RunDirError(f"{run_dir} is not a directory (expected a run directory written by `lmcb run`)")
    record = _read_record(run_dir / "record.json")
    run_id = run_id_of(record["config"], record["code_version"])
    metrics = (_rate_metrics(run_dir / "rates.csv") + _profile_metrics(run_dir / "profiles.nc")
               + _record_metrics(record))
    # One value per (name, time), the last one winning, as the primary key demands; NaN (e.g. the
    # radius of a disc that is not there) is stored as NULL, as SQLite would do anyway.
    metrics = [{**m, "value": None if math.isnan(m["value"]) else m["value"]}
               for m in {(m["name"], m["time"]): m for m in metrics}.values()]
    files = {}
    for name, kind in RUN_FILES.items():
        if (run_dir / name).is_file():
            files[(run_dir / name).resolve()] = kind
    for path, kind in (artefacts.items() if isinstance(artefacts, Mapping) else artefacts):
        files[Path(path).resolve()] = kind  # the caller's kind wins over the standard one
    rows = [_artefact_row(path, kind) for path, kind in files.items()]
    return RunBundle(run_id, _run_row(record, run_id, profile, run_dir), metrics, rows)


def _read_record(path: Path) -> dict:
    """The parsed ``record.json``, checked for the keys the database needs."""
    try:
        record = json.loads(path.read_text())
    except FileNotFoundError:
        raise RunDirError(f"{path} does not exist: is {path.parent} a run directory written by `lmcb run`?") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunDirError(f"{path} cannot be read as JSON ({exc}): the file is corrupt or still being written") from exc
    if not isinstance(record, dict):
        raise RunDirError(f"{path} holds a {type(record).__name__}, not a run record (a JSON object)")
    missing = [k for k in ("case_id", "config", "status", "code_version") if k not in record]
    if missing:
        raise RunDirError(f"{path} lacks the key(s) {', '.join(missing)} of a run record")
    if not isinstance(record["config"], dict):
        raise RunDirError(f"{path}: 'config' must be the resolved scene (a JSON object)")
    if record["status"] not in STATUSES:
        raise RunDirError(f"{path}: status {record['status']!r} is not one of {', '.join(STATUSES)}")
    return record


def _rate_metrics(path: Path) -> list[dict]:
    """``n_domain`` at each row of ``rates.csv`` and the injected/accreted/lost rates at each interval end.

    A rate is the difference of the cumulative counts over the interval divided by its length, in
    particles per unit (code) time. A missing file gives no metrics: a run that failed early has none.
    """
    if not path.is_file():
        return []
    try:
        with path.open(newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header != RATE_COLUMNS:
                raise RunDirError(f"{path}: header {header} is not {','.join(RATE_COLUMNS)}")
            rows = [[float(x) for x in row] for row in reader if row]
    except (OSError, UnicodeDecodeError) as exc:
        raise RunDirError(f"{path} cannot be read ({exc})") from exc
    except ValueError as exc:
        if isinstance(exc, RunDirError):
            raise
        raise RunDirError(f"{path}: a row is not {len(RATE_COLUMNS)} numbers ({exc})") from exc
    if any(len(r) != len(RATE_COLUMNS) for r in rows):
        raise RunDirError(f"{path}: every row must have {len(RATE_COLUMNS)} values")
    metrics = [{"name": "n_domain", "time": r[0], "value": r[1]} for r in rows]
    for prev, cur in zip(rows, rows[1:]):
        dt = cur[0] - prev[0]
        if not dt > 0:
            raise RunDirError(f"{path}: times must increase (t = {prev[0]:g} then {cur[0]:g})")
        for col, name in ((2, "injected_rate"), (3, "accreted_rate"), (4, "lost_rate")):
            metrics.append({"name": name, "time": cur[0], "value": (cur[col] - prev[col]) / dt})
    return metrics


def _profile_metrics(path: Path) -> list[dict]:
    """The disc diagnostics of ``profiles.nc`` found among ``PROFILE_METRICS``; none if the file is absent."""
    if not path.is_file():
        return []
    import xarray as xr  # lazily: a second of import time that only this needs

    try:
        # decode_times=False: simulation time is a plain number, never a calendar date.
        with xr.open_dataset(path, decode_times=False) as ds:
            present = [name for name in PROFILE_METRICS if name in ds.data_vars]
            if present and "time" not in ds.coords:
                raise RunDirError(f"{path} has no 'time' coordinate for {', '.join(present)}")
            metrics = []
            for name in present:
                var = ds[name]
                if var.dims != ("time",):
                    log.warning("%s: %s has dimensions %s, not (time,): not ingested", path, name, var.dims)
                    continue
                metrics += [{"name": name, "time": float(t), "value": float(v)}
                            for t, v in zip(var["time"].values, var.values)]
    except RunDirError:
        raise
    except (OSError, ValueError, RuntimeError) as exc:
        raise RunDirError(f"{path} cannot be read as netCDF ({exc})") from exc
    return metrics


def _record_metrics(record: dict) -> list[dict]:
    """The final energy error of the record's health counters, at the time the run reached."""
    err, t = (record.get("health") or {}).get("energy_error"), record.get("t_reached")
    if err is None or t is None:
        return []
    return [{"name": "energy_error", "time": float(t), "value": float(err)}]


def _artefact_row(path: Path, kind: str) -> dict:
    """Path (as stored), kind, sha256 and size of one artefact file."""
    if not isinstance(kind, str) or not kind:
        raise RunDirError(f"artefact {path}: the kind must be a non-empty string, not {kind!r}")
    if not path.is_file():
        raise RunDirError(f"artefact {path} (kind {kind!r}) does not exist; nothing was ingested")
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            digest.update(chunk)
    return {"path": _stored_path(path), "kind": kind, "sha256": digest.hexdigest(), "size_bytes": path.stat().st_size}


def _stored_path(path: Path) -> str:
    """Relative to the working directory (the project root, where the pipeline runs) when inside it."""
    path = Path(path).resolve()
    try:
        return path.relative_to(Path.cwd().resolve()).as_posix()
    except ValueError:
        return path.as_posix()


def _run_row(record: dict, run_id: str, profile: str, run_dir: Path) -> dict:
    """The ``runs`` row of a record: scalar columns for querying, the full record as JSON beside them."""
    health = record.get("health") or {}
    where = run_dir / "record.json"
    row = {"run_id": run_id, "case_id": str(record["case_id"]), "profile": profile, "status": record["status"],
           "error": record.get("error"), "code_version": record["code_version"],
           **parse_code_version(record["code_version"]),
           "host": record.get("host"), "started": _utc(record.get("started")), "finished": _utc(record.get("finished")),
           "run_dir": _stored_path(run_dir), "config_json": canonical_json(record["config"]),
           "health_json": json.dumps(health, sort_keys=True), "record_json": json.dumps(record, sort_keys=True)}
    for key in ("t_end", "t_reached", "wall_s", "cpu_s", "compile_s"):
        row[key] = _number(record.get(key), float, where, key)
    for key in ("steps", "particle_steps", "n_final"):
        row[key] = _number(record.get(key), int, where, key)
    for key in ("min_density", "min_internal_energy", "energy_error", "momentum_error"):
        row[key] = _number(health.get(key), float, where, f"health.{key}")
    row["nonfinite_events"] = _number(health.get("nonfinite_events"), int, where, "health.nonfinite_events")
    return row


def _number(value, cast, where: Path, key: str):
    """``cast(value)``, with None for missing and NaN (stored as NULL on every backend alike)."""
    if value is None:
        return None
    try:
        value = cast(value)
    except (TypeError, ValueError):
        raise RunDirError(f"{where}: {key} = {value!r} is not a number") from None
    return None if isinstance(value, float) and math.isnan(value) else value


def _utc(stamp: str | None) -> str | None:
    """A record's time stamp (``2026-12-15T20:11:41+0000``) as ISO-8601 UTC, so that text order is time order."""
    if not stamp:
        return None
    for parse in (datetime.fromisoformat, lambda s: datetime.strptime(s, "%Y-%m-%dT%H:%M:%S%z")):
        try:
            t = parse(stamp)
        except (TypeError, ValueError):
            continue
        return (t if t.tzinfo else t.replace(tzinfo=timezone.utc)).astimezone(timezone.utc).isoformat()
    return str(stamp)  # unknown format: kept as written rather than refused
