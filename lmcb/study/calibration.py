"""The stream calibration (experiments/calibration.yaml): its readings, their runs and scenes.

A *reading* is a set of scene keys that the paper's words about the L1 stream allow (§2: "arbitrary
spreading and height ... of the order of 1 radian and 3e-2"). Each reading runs the file's cases at
its profile; ``lmcb.analysis.calibration`` puts the reduced runs beside the paper's numbers:

    spec = load("experiments/calibration.yaml")
    for reading, case in runs(spec):
        scene = reading_scene(grid, spec, reading, case)      # what `lmcb run` runs

``lmcb calibration scene READING CASE`` prints a reading's scene, ``lmcb calibration table`` writes
the table; ``snakemake calibration`` does both for every run.
"""
from __future__ import annotations

from pathlib import Path

import jsonschema

from lmcb.analysis import calibration as table
from lmcb.engine import scene as scene_mod

SCHEMA = {
    "type": "object", "additionalProperties": False,
    "required": ["profile", "cases", "readings", "targets"],
    "properties": {
        "title": {"type": "string"},
        "profile": {"type": "string"},
        "scene": {"type": "object"},
        "cases": {"type": "array", "minItems": 1, "items": {"type": "string"}},
        "readings": {"type": "object", "minProperties": 1, "additionalProperties": {
            "type": "object", "additionalProperties": False, "required": ["description", "scene"],
            "properties": {"description": {"type": "string"}, "scene": {"type": "object"},
                           "cases": {"type": "array", "items": {"type": "string"}},
                           "stop": {"type": "object", "additionalProperties": {
                               "type": "object", "additionalProperties": False, "required": ["t_end", "reason"],
                               "properties": {"t_end": {"type": "number", "exclusiveMinimum": 0},
                                              "reason": {"type": "string", "minLength": 1}}}}}}},
        "targets": {"type": "array", "minItems": 1, "items": {
            "type": "object", "additionalProperties": False, "required": ["metric", "case", "range", "source"],
            "properties": {"metric": {"type": "string"}, "case": {"type": "string"}, "versus": {"type": "string"},
                           "range": {"type": "array", "minItems": 2, "maxItems": 2, "items": {"type": "number"}},
                           "source": {"type": "string"}}}},
    },
}


class CalibrationError(ValueError):
    """A calibration file that cannot be used, naming the key."""


def study_name(path) -> str:
    """A calibration file's study name, its file name without suffix: the folder of its results
    (``results/<name>/``) and of its recorded runs (``results-of-record/<name>/``)."""
    return Path(path).stem


def runs(spec: dict) -> list[tuple[str, str]]:
    """Every (reading, case) pair the calibration runs."""
    return [(r, c) for r in spec["readings"] for c in table.cases_of(spec, r)]


def reading_scene(grid, spec: dict, reading: str, case: str) -> dict:
    """The resolved scene of one case under one reading: the case at the calibration profile, the
    shared keys, then the reading's."""
    if reading not in spec["readings"]:
        raise CalibrationError(f"reading {reading!r} does not exist; allowed: {', '.join(spec['readings'])}")
    scene = grid.scene(case, spec["profile"])
    for key, value in {**spec.get("scene", {}), **spec["readings"][reading]["scene"]}.items():
        scene_mod.set_key(scene, key, value)
    scene["description"] += f" Calibration reading {reading!r}: {spec['readings'][reading]['description']}."
    stop = spec["readings"][reading].get("stop", {}).get(case)
    if stop is not None:
        # A run ended before the profile's t_end resumes to it when the stop is removed (t_end is resumable).
        scene_mod.set_key(scene, "time.t_end", stop["t_end"])
    return scene_mod.validate(scene)


def load(path) -> dict:
    """The calibration file, validated; every target names a known metric and a case the readings run."""
    path = Path(path)
    if not path.is_file():
        raise CalibrationError(f"calibration file {str(path)!r} does not exist")
    spec = scene_mod.load_yaml(path.read_text())
    try:
        jsonschema.validate(spec, SCHEMA)
    except jsonschema.ValidationError as exc:
        where = ".".join(map(str, exc.absolute_path)) or "(top level)"
        raise CalibrationError(f"calibration file: {where}: {exc.message}") from None
    for reading, r in spec["readings"].items():
        for case in r.get("stop", {}):
            if case not in table.cases_of(spec, reading):
                raise CalibrationError(f"calibration file: readings.{reading}.stop: case {case!r} is not one the "
                                       f"reading runs ({', '.join(table.cases_of(spec, reading))})")
    known = sorted(set(table.METRICS) | set(table.RECORD_METRICS) | set(table.DIAGNOSTICS))
    for t in spec["targets"]:
        if t["metric"] not in known:
            raise CalibrationError(f"calibration file: targets: metric {t['metric']!r} is not one of {', '.join(known)}")
        for key in ("case", "versus"):
            if key in t and t[key] not in spec["cases"]:
                raise CalibrationError(f"calibration file: targets: {key} {t[key]!r} is not in cases "
                                       f"({', '.join(spec['cases'])})")
    return spec
