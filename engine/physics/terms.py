"""The registry of dissipation terms: each declares itself once, in its own module.

A dissipation (``physics.dissipation`` of a scene) is a ``Dissipation`` record registered by the
module that implements it (``lmcb.engine.physics.dissipation``, ``.switches``, ``.eos_damping``):
its name, the pair-loop branch it compiles (``pair_form``, a constant of ``lmcb.engine.step_loops``),
its scene block with defaults and bounds (``params``), its particle arrays, its combination rules
and its hooks into the step. The scene schema (``lmcb.engine.scene``), ``Physics``
(``lmcb.engine.physics_options``), the particle arrays (``lmcb.engine.particles``), the scheme's
per-particle terms (``lmcb.engine.scheme``) and the integrator's kicks (``lmcb.engine.simulation``)
are built from the registry, so a new switch is one module, its test and the grid (docs/design.md).

This module imports no term: ``lmcb.engine.physics`` imports them all, so the registry is full once
the package is imported.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

#: JSON Schema bounds a ``Param`` may carry, and how ``Physics`` checks each (value, bound) -> ok.
_BOUNDS = {"minimum": lambda v, b: v >= b, "exclusiveMinimum": lambda v, b: v > b,
           "maximum": lambda v, b: v <= b, "exclusiveMaximum": lambda v, b: v < b}


@dataclass(frozen=True)
class Param:
    """One coefficient of a term.

    ``attr`` is its name on ``Physics`` (``ph.mm_alpha0``); ``key`` its key in the term's scene block
    (``physics.av_mm.alpha0``), or None for a value derived from the scene (``Dissipation.derive``);
    ``schema`` its JSON Schema apart from the default (type, bounds, enum, description).
    """

    attr: str | None
    key: str | None
    default: object
    schema: dict

    def scene_schema(self) -> dict:
        return {**self.schema, "default": self.default}

    def problem(self, value) -> str | None:
        """What is wrong with ``value`` by the schema's bounds and enum (None: nothing)."""
        if "enum" in self.schema:
            if value not in self.schema["enum"]:
                return ", ".join(map(str, self.schema["enum"]))
            return None
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            return "a number"
        for bound, ok in _BOUNDS.items():
            if bound in self.schema and not ok(value, self.schema[bound]):
                symbol = {"minimum": ">=", "exclusiveMinimum": ">", "maximum": "<=", "exclusiveMaximum": "<"}[bound]
                return f"{symbol} {self.schema[bound]:g}"
        return None


def _no_check(scene: dict) -> str | None:
    return None


@dataclass(frozen=True)
class Evolved:
    """A per-particle scalar a term integrates in time, d(value)/dt = rate, kept within [0, cap].

    Particle arrays ``value`` (the state), ``pred`` (its prediction at the evaluation's time, what
    the force loop reads, as it reads the predicted eps) and ``rate`` (written by the term's
    ``rate`` hook); ``cap`` names the Physics attribute of the upper bound. The global step and the
    block steps both advance it (``lmcb.engine.physics.evolved``), each particle on its own step.
    """

    value: str
    pred: str
    rate: str
    cap: str

    def arrays(self, particles, physics) -> tuple:
        """(value, pred, rate) arrays of ``particles`` and the cap from ``physics``."""
        return (getattr(particles, self.value), getattr(particles, self.pred), getattr(particles, self.rate),
                getattr(physics, self.cap))


@dataclass(frozen=True)
class Dissipation:
    """A value of ``physics.dissipation`` and everything the engine needs to know of it.

    Attributes
    ----------
    name : str
        The scene value (``av_mm``).
    pair_form : str
        The name of the ``lmcb.engine.step_loops`` constant whose branch the pair loops compile
        (``AV_ALPHA``: the pair's alpha is the mean of a per-particle coefficient ``dcoef``). A
        switch that feeds an existing form needs no pair-loop code.
    summary : str
        Its clause in the description of ``physics.dissipation`` (with the equations).
    block, block_description, params : str, str, tuple of Param
        Its coefficients, the scene block ``physics.<block>`` (None: it has none).
    fields : dict
        Particle arrays it needs, name -> (dtype, components, meaning [units]); they exist only
        when it is the scene's dissipation (``lmcb.engine.particles``).
    initial : dict
        Initial value of some of those arrays for a new particle (others start at 0).
    curl : bool
        Whether it needs curl v (the force loop computes it then).
    block_steps : bool
        Whether block steps can advance it.
    stiff : bool
        Whether a global step whose new limit falls below half of it is rejected and retried
        (``Simulation.step``).
    stiff_rows : callable(particles, rows) -> bool array, or None
        Block steps of a stiff term: the rows where its own stiffness sets the limit; a step
        found over-long there (or leaving eps <= 0 anywhere) rejects the cycle
        (``lmcb.engine.blocksteps``). Elsewhere a limit falling within a step is the block
        scheme's ordinary business, as without the term.
    check : callable(scene) -> str or None
        Combination rules on the resolved scene: the message of a refusal, or None.
    derive : callable(scene) -> dict or None
        Values of the params with ``key = None``, from the resolved scene (e.g. its units).
    prepare : callable(scheme, particles, rho) -> (signal_cs, dcoef) or None
        Before the pair force loop: the sound speed of the pairs' signal and the per-particle
        coefficient array of the pair form (None: ``(p.cs, empty)``).
    rate : callable(scheme, particles) or None
        After the force loop: the rates of its evolved state on the evaluated rows (``scheme.rows``).
    evolved : Evolved or None
        Its per-particle state integrated in time (kicked and predicted like eps).
    snapshot : dict
        Snapshot field name -> particle array written with every snapshot.
    """

    name: str
    pair_form: str
    summary: str
    block: str | None = None
    block_description: str = ""
    params: tuple = ()
    fields: dict = field(default_factory=dict)
    initial: dict = field(default_factory=dict)
    curl: bool = False
    block_steps: bool = False
    stiff: bool = False
    stiff_rows: Callable | None = None
    check: Callable = _no_check
    derive: Callable | None = None
    prepare: Callable | None = None
    rate: Callable | None = None
    evolved: Evolved | None = None
    snapshot: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.params and self.block is None:
            raise ValueError(f"dissipation {self.name!r}: params need a scene block")
        scene_keys = [p.key for p in self.params if p.key is not None]
        if len(set(scene_keys)) != len(scene_keys):
            raise ValueError(f"dissipation {self.name!r}: a key of physics.{self.block} is declared twice")
        if self.stiff and self.block_steps and self.stiff_rows is None:
            raise ValueError(f"dissipation {self.name!r}: a stiff term advanced by block steps needs stiff_rows")
        ev = self.evolved
        if ev is not None and not ({ev.value, ev.pred, ev.rate} <= set(self.fields) and self.rate is not None):
            raise ValueError(f"dissipation {self.name!r}: its evolved state needs the fields {ev.value}, {ev.pred}, "
                             f"{ev.rate} and a rate hook")

    def block_schema(self) -> dict:
        """The JSON Schema of its block ``physics.<block>``."""
        return {"type": "object", "additionalProperties": False, "default": {},
                "description": self.block_description,
                "properties": {p.key: p.scene_schema() for p in self.params if p.key is not None}}


#: name -> Dissipation, in the order of registration (the order of the scene's enum).
DISSIPATIONS: dict[str, Dissipation] = {}


def register(term: Dissipation) -> Dissipation:
    """Add a dissipation to the registry; a name, a block or a Physics attribute may be declared once."""
    if term.name in DISSIPATIONS:
        raise ValueError(f"dissipation {term.name!r} is registered twice")
    taken = {p.attr for t in DISSIPATIONS.values() for p in t.params if p.attr}
    blocks = {t.block for t in DISSIPATIONS.values() if t.block}
    if term.block in blocks:
        raise ValueError(f"dissipation {term.name!r}: scene block physics.{term.block} is already declared")
    clash = taken & {p.attr for p in term.params if p.attr}
    if clash:
        raise ValueError(f"dissipation {term.name!r}: Physics attribute(s) {sorted(clash)} already declared")
    DISSIPATIONS[term.name] = term
    return term


def get_dissipation(name: str) -> Dissipation:
    try:
        return DISSIPATIONS[name]
    except KeyError:
        raise ValueError(f"dissipation: invalid value {name!r}; allowed: {', '.join(DISSIPATIONS)}") from None


def parameters() -> dict:
    """Physics attribute -> Param, of every registered term."""
    return {p.attr: p for t in DISSIPATIONS.values() for p in t.params if p.attr}


def particle_fields() -> dict:
    """Particle array -> (dtype, components, meaning, the dissipation that needs it)."""
    out = {}
    for term in DISSIPATIONS.values():
        for name, spec in term.fields.items():
            if name in out:
                raise ValueError(f"particle field {name!r} is declared by {out[name][3]!r} and {term.name!r}")
            out[name] = (*spec, term.name)
    return out


def physics_values(scene: dict) -> dict:
    """Physics attribute -> value of every term's params, read from a resolved scene."""
    ph = scene["physics"]
    values = {}
    for term in DISSIPATIONS.values():
        for p in term.params:
            if p.attr and p.key is not None:
                values[p.attr] = ph[term.block][p.key]
        if term.derive is not None:
            values.update(term.derive(scene))
    return values
