"""The model grid (SPEC §7, §10): case ids ↔ axes, selections, profiles, resolved scenes.

``experiments/grid.yaml`` holds the data (axes, exclusion rules, the step factors some physics
asks for, the paper's selection with each case's t_end, the resolution profiles); this module
validates it and turns a case id and a profile into the resolved scene ``lmcb run`` accepts:

    grid = Grid.load("experiments/grid.yaml")
    grid.cases("paper")                         # the 25 case ids of SPEC §7
    scene = grid.scene("erf-const-av-g1.1-inviscid", "quick")

Every error is a ``GridError`` naming the axis, case or profile and the allowed values.
"""
from __future__ import annotations

import copy
import itertools
from dataclasses import dataclass
from pathlib import Path

import jsonschema

from lmcb import caseid
from lmcb.caseid import AXES, CaseId
from lmcb.engine import scene as scene_mod
from lmcb.engine.scheme import block_steps_allowed

_PROFILE = {
    "type": "object", "additionalProperties": False,
    "required": ["description", "scale", "t_end_factor", "dt_snapshot", "dt_rates"],
    "properties": {
        "description": {"type": "string"},
        "scale": {"type": "number", "exclusiveMinimum": 0},
        "t_end_factor": {"type": "number", "exclusiveMinimum": 0},
        "dt_snapshot": {"type": "number", "exclusiveMinimum": 0},
        "dt_rates": {"type": "number", "exclusiveMinimum": 0},
        "max_steps": {"type": "integer", "minimum": 1},
        "block_levels": {"type": "integer", "minimum": 0},
        "selection": {"type": "string"},
        "scene": {"type": "object"},
    },
}
GRID_SCHEMA = {
    "type": "object", "additionalProperties": False,
    "required": ["base_scene", "axes", "constant_h", "exclude", "selections", "profiles"],
    "properties": {
        "base_scene": {"type": "string"},
        "axes": {"type": "object", "additionalProperties": False, "required": list(AXES),
                 "properties": {a: {"type": "array", "minItems": 1} for a in AXES}},
        "constant_h": {"type": "object", "additionalProperties": {"type": "number", "exclusiveMinimum": 0}},
        "exclude": {"type": "array", "items": {
            "type": "object", "additionalProperties": False, "required": ["when", "reason"],
            "properties": {"when": {"type": "object", "minProperties": 1}, "reason": {"type": "string"}}}},
        "numerics": {"type": "array", "items": {
            "type": "object", "additionalProperties": False, "required": ["when", "scene", "reason"],
            "properties": {"when": {"type": "object", "minProperties": 1},
                           "scene": {"type": "object", "minProperties": 1}, "reason": {"type": "string"}}}},
        "selections": {"type": "object", "required": ["paper", "full_t_end"], "properties": {
            "paper": {"type": "object", "minProperties": 1, "additionalProperties": {
                "type": "object", "required": ["t_end"], "additionalProperties": False,
                "properties": {"t_end": {"type": "number", "exclusiveMinimum": 0}}}},
            "full_t_end": {"type": "number", "exclusiveMinimum": 0}},
            # further selections: lists of case ids of the paper selection
            "additionalProperties": {"type": "array", "minItems": 1, "items": {"type": "string"}}},
        "profiles": {"type": "object", "minProperties": 1, "additionalProperties": _PROFILE},
    },
}


class GridError(ValueError):
    """A case id, profile or selection the grid does not have, with the allowed values."""


@dataclass(frozen=True)
class Profile:
    name: str
    description: str
    scale: float
    t_end_factor: float
    dt_snapshot: float
    dt_rates: float
    max_steps: int | None = None
    #: block steps (time.block_levels) for the cases whose physics allows them
    #: (lmcb.engine.scheme.block_steps_allowed); the others keep the global step
    block_levels: int = 0
    #: the selection the workflow runs at this profile when its config says `selection: profile`
    selection: str = "paper"
    #: scene keys (dotted, as `lmcb run --set` takes them) set on every case of the profile
    scene: dict | None = None


class Grid:
    """The grid file, validated. Build with ``Grid.load(path)``."""

    def __init__(self, data: dict, base_dir: Path):
        try:
            jsonschema.validate(data, GRID_SCHEMA)
        except jsonschema.ValidationError as exc:
            where = ".".join(map(str, exc.absolute_path)) or "(top level)"
            raise GridError(f"grid file: {where}: {exc.message}") from None
        self.data = data
        self.axes = {a: [str(v).lower() if isinstance(v, bool) else str(v) for v in data["axes"][a]] for a in AXES}
        self.base_scene_path = (base_dir / data["base_scene"]).resolve()
        self.profiles = {name: Profile(name=name, **p) for name, p in data["profiles"].items()}
        missing = sorted(set(self.axes["kernel"]) - set(data["constant_h"]))
        if missing:
            raise GridError(f"grid file: constant_h: no value for kernel(s) {', '.join(missing)}")
        for cid in data["selections"]["paper"]:
            self.parse(cid)  # a typo in the paper selection fails when the grid loads
        for name, ids in self.named_selections.items():
            outside = [c for c in ids if c not in data["selections"]["paper"]]
            if outside:
                raise GridError(f"grid file: selections.{name}: {', '.join(outside)} not in the paper selection")
        for i, rule in enumerate(data.get("numerics", [])):
            for axis, value in rule["when"].items():
                if axis not in self.axes:
                    raise GridError(f"grid file: numerics[{i}].when: {axis!r} is not an axis; "
                                    f"allowed: {', '.join(AXES)}")
                if not any(_same(v, value) for v in self.axes[axis]):
                    raise GridError(f"grid file: numerics[{i}].when.{axis}: {value!r} is not on the grid; "
                                    f"allowed: {', '.join(self.axes[axis])}")
        for prof in self.profiles.values():
            if prof.selection not in self.selection_names:
                raise GridError(f"grid file: profiles.{prof.name}.selection: {prof.selection!r} does not exist; "
                                f"allowed: {', '.join(self.selection_names)}")

    @property
    def named_selections(self) -> dict:
        """The selections listed by case id (beyond ``paper`` and ``full``)."""
        return {k: v for k, v in self.data["selections"].items() if k not in ("paper", "full_t_end")}

    @property
    def selection_names(self) -> list[str]:
        return ["paper", "full", *self.named_selections]

    @classmethod
    def load(cls, path) -> "Grid":
        """The grid file at ``path``; its ``base_scene`` is read relative to it."""
        path = Path(path)
        if not path.is_file():
            raise GridError(f"grid file {str(path)!r} does not exist")
        return cls(scene_mod.load_yaml(path.read_text()), path.parent)

    # -- case ids (read and written by lmcb.caseid) ---------------------------------------------
    def parse(self, case_id: str) -> CaseId:
        """The axes of a case id; refuses ids off the grid: unknown values, options that are no
        axis of it (conduction, kmean, gradh) and excluded combinations."""
        try:
            axes = caseid.parse(case_id)
        except caseid.CaseIdError as exc:
            raise GridError(str(exc)) from None
        if not axes.on_grid_axes:
            raise GridError(f"case id {case_id!r}: conduction, kmean and gradh are not axes of the grid "
                            f"({', '.join(AXES)})")
        for axis in ("kernel", "adaptive", "dissipation", "gamma", "viscosity"):
            value = getattr(axes, axis)
            if value not in self.axes[axis]:
                raise GridError(f"case id {case_id!r}: {axis} {value!r} is not on the grid; "
                                f"allowed: {', '.join(self.axes[axis])}")
        self.check(axes)
        return axes

    def check(self, axes: CaseId) -> None:
        """Refuse a combination an exclusion rule names."""
        values = axes.as_dict()
        for rule in self.data["exclude"]:
            if all(_same(values[k], v) for k, v in rule["when"].items()):
                cond = ", ".join(f"{k} = {v}" for k, v in rule["when"].items())
                raise GridError(f"case {axes.case_id!r}: the combination {cond} is excluded: {rule['reason']}")

    def numerics(self, axes: CaseId) -> dict:
        """The scene keys the grid's ``numerics`` rules set on a case (every rule whose ``when``
        matches, later rules winning): step factors that a physics asks for at every profile."""
        values = axes.as_dict()
        keys: dict = {}
        for rule in self.data.get("numerics", []):
            if all(_same(values[k], v) for k, v in rule["when"].items()):
                keys.update(rule["scene"])
        return keys

    def cases(self, selection: str = "paper") -> list[str]:
        """Case ids of a selection: ``paper`` (SPEC §7), ``full`` (the factorial minus exclusions) or
        one listed in the grid file."""
        if selection == "paper":
            return list(self.data["selections"]["paper"])
        if selection in self.named_selections:
            return list(self.named_selections[selection])
        if selection == "full":
            out = []
            for combo in itertools.product(*(self.axes[a] for a in AXES)):
                values = dict(zip(AXES, combo))
                axes = CaseId(**{**values, "refine": values["refine"] == "true", "xsph": values["xsph"] == "true"})
                try:
                    self.check(axes)
                except GridError:
                    continue
                out.append(axes.case_id)
            return out
        raise GridError(f"selection {selection!r} does not exist; allowed: {', '.join(self.selection_names)}")

    def profile(self, name: str) -> Profile:
        if name not in self.profiles:
            raise GridError(f"profile {name!r} does not exist; allowed: {', '.join(self.profiles)}")
        return self.profiles[name]

    def t_end(self, case_id: str, profile: str) -> float:
        paper = self.data["selections"]["paper"]
        base = paper[case_id]["t_end"] if case_id in paper else self.data["selections"]["full_t_end"]
        return base * self.profile(profile).t_end_factor

    # -- scenes -----------------------------------------------------------------------------
    def scene(self, case_id: str, profile: str = "quick") -> dict:
        """The resolved scene of a case at a profile (what ``lmcb case`` prints)."""
        axes = self.parse(case_id)
        prof = self.profile(profile)
        scene = copy.deepcopy(scene_mod.load_yaml(self.base_scene_path.read_text()))
        scene["name"] = case_id
        scene["description"] = (f"Grid case {case_id} at the {profile!r} profile ({prof.description}); "
                                f"base scene {self.base_scene_path.name}.")
        ph = scene.setdefault("physics", {})
        ph.update(kernel=axes.kernel, adaptive=axes.adaptive_mode, dissipation=axes.dissipation,
                  refine=axes.refine, xsph=axes.xsph, gamma=axes.gamma_value)
        if axes.viscosity != "inviscid":
            m = axes.m_viscosity
            ph["viscosity"] = {"model": "turbulent", "m_shear": m, "m_bulk": m}  # M1 = M2 = M (paper §4)
        inj = scene["injection"]
        inj["delta"] = inj["delta"] * prof.scale
        inj["h"] = self.data["constant_h"][axes.kernel] * prof.scale
        inj["height"] = max(inj["height"], inj["delta"])  # the cone must hold one layer of sites
        scene["time"]["t_end"] = self.t_end(case_id, profile)
        if prof.max_steps is not None:
            scene["time"]["max_steps"] = prof.max_steps
        if prof.block_levels and block_steps_allowed(axes.dissipation, "none" if axes.viscosity == "inviscid"
                                                     else "turbulent"):
            scene["time"]["block_levels"] = prof.block_levels
        scene.setdefault("output", {}).update(dt_snapshot=prof.dt_snapshot, dt_rates=prof.dt_rates)
        for key, value in (prof.scene or {}).items():
            scene_mod.set_key(scene, key, value)
        for key, value in self.numerics(axes).items():
            scene_mod.set_key(scene, key, value)
        try:
            resolved = scene_mod.validate(scene)
        except scene_mod.SceneError as exc:
            raise GridError(f"case {case_id!r} at profile {profile!r}: {exc}") from None
        if caseid.case_id(resolved) != case_id:  # the id must say everything the scene does
            raise GridError(f"case {case_id!r}: resolved scene reads as {caseid.case_id(resolved)!r}")
        return resolved

    def scene_yaml(self, case_id: str, profile: str = "quick") -> str:
        return scene_mod.dump(self.scene(case_id, profile))


def _same(value: str, wanted) -> bool:
    return value == (str(wanted).lower() if isinstance(wanted, bool) else str(wanted))
