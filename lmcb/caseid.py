"""Case ids (SPEC §10): the one place where the project's run names are written and read.

A case id spells out every physics option of a scene:

    {kernel}-{adaptive}-{dissipation}[-refine][-xsph]-g{gamma}-{viscosity}[-{conduction}][-kmean][-gradh]

adaptive is ``const`` or ``asph``; gamma is written 1.667, 1.1, 1.01 (:func:`gamma_tag`);
viscosity is ``inviscid``, ``ns{M}`` (turbulent, D.13's M as ``2e-05``) or ``nu{nu}`` (constant);
conduction, off in the paper's grid, adds ``condk{kappa}`` (constant) or ``condvisc`` (D.29)
only when it is on; the ASPH options add ``kmean`` (C.8's kernel average,
``physics.asph.symmetrisation: kernel_mean``) and ``gradh`` (the grad-h form C.11-C.13,
``physics.asph.grad_h: true``), last and only when on. So the grid's ids are SPEC §10's, and an
id made for any other scene still says everything it runs.

The other names the studies give their runs are built from the same parts:

* an accuracy-cost *choice*, ``{kernel}-{adaptive}-{dissipation}[-refine]``: the head of a case
  id (:func:`choice_id`, :func:`parse_choice`); its binary case at gamma g is
  ``{choice}-g{g}-inviscid`` (:func:`case_of_choice`);
* an accuracy-cost job's run, ``ac-{choice}-{problem}-{resolution}``, and the benchmark's,
  ``bench-{choice}`` (:func:`job_name`, :func:`parse_job_name`, :func:`bench_name`), the
  resolution written by :func:`format_resolution`.

    >>> parse("erf-const-eos_damping-refine-g1.667-ns2e-05").m_viscosity
    2e-05
    >>> str(parse("cubic-asph-av-g1.1-inviscid-kmean"))
    'cubic-asph-av-g1.1-inviscid-kmean'

This module imports nothing else of lmcb: the engine's scenes, the analysis and the study may
all use it.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

#: The seven axes of the model grid (SPEC §7), in case-id order: the coordinates a combined
#: profile dataset is indexed by.
AXES = ("kernel", "adaptive", "dissipation", "refine", "xsph", "gamma", "viscosity")
#: A scene's ``physics.adaptive`` -> the id's tag, and back.
ADAPTIVE_TAG = {"constant": "const", "asph": "asph"}
ADAPTIVE_MODE = {tag: mode for mode, tag in ADAPTIVE_TAG.items()}
#: Gamma tags whose value is not their own decimal number.
GAMMA_VALUES = {"1.667": 5.0 / 3.0}

_NUM = r"[0-9]+(?:\.[0-9]+)?(?:e[-+][0-9]+)?"  # a number as Python's :g writes it
_HEAD = r"(?P<kernel>[a-z0-9_]+)-(?P<adaptive>[a-z]+)-(?P<dissipation>[a-z0-9_]+)(?P<refine>-refine)?"
CASE_ID_RE = re.compile(
    "^" + _HEAD + r"(?P<xsph>-xsph)?-g(?P<gamma>[0-9.]+)"
    rf"-(?P<viscosity>inviscid|ns[0-9.]+e[-+][0-9]+|nu{_NUM})"
    rf"(?:-(?P<conduction>condk{_NUM}|condvisc))?(?P<kmean>-kmean)?(?P<gradh>-gradh)?$")
#: An accuracy-cost choice (also the ``choice`` wildcard of workflow/rules/accuracy_cost.smk).
CHOICE_PATTERN = r"[a-z0-9_]+-(const|asph)-[a-z0-9_]+(-refine)?"
CHOICE_RE = re.compile("^" + _HEAD + "$")
JOB_RE = re.compile(rf"^ac-(?P<choice>.+)-(?P<problem>[a-z]+)-(?P<resolution>{_NUM})$")
FORMAT = "{kernel}-{adaptive}-{dissipation}[-refine][-xsph]-g{gamma}-{viscosity}"


class CaseIdError(ValueError):
    """A name that does not read as a case id (or a choice, or a job's run name)."""


@dataclass(frozen=True)
class CaseId:
    """A case id, read into its parts (the tags as the id writes them)."""

    kernel: str
    adaptive: str
    dissipation: str
    refine: bool = False
    xsph: bool = False
    gamma: str = "1.1"
    viscosity: str = "inviscid"
    conduction: str | None = None
    kmean: bool = False
    gradh: bool = False

    def __str__(self) -> str:
        parts = [self.choice] + ["xsph"] * self.xsph + [f"g{self.gamma}", self.viscosity]
        parts += [self.conduction] * (self.conduction is not None) + ["kmean"] * self.kmean + ["gradh"] * self.gradh
        return "-".join(parts)

    @property
    def case_id(self) -> str:
        return str(self)

    @property
    def choice(self) -> str:
        """The head ``{kernel}-{adaptive}-{dissipation}[-refine]`` (an accuracy-cost choice)."""
        return "-".join([self.kernel, self.adaptive, self.dissipation] + ["refine"] * self.refine)

    @property
    def adaptive_mode(self) -> str:
        """The scene's ``physics.adaptive`` (``constant`` or ``asph``)."""
        if self.adaptive not in ADAPTIVE_MODE:
            raise CaseIdError(f"case id {str(self)!r}: adaptive {self.adaptive!r} is not one of "
                              f"{', '.join(ADAPTIVE_MODE)}")
        return ADAPTIVE_MODE[self.adaptive]

    @property
    def gamma_value(self) -> float:
        return GAMMA_VALUES.get(self.gamma, float(self.gamma))

    @property
    def m_viscosity(self) -> float:
        """D.13's M of a turbulent-viscosity case (0 otherwise)."""
        return float(self.viscosity[2:]) if self.viscosity.startswith("ns") else 0.0

    @property
    def on_grid_axes(self) -> bool:
        """Whether the id is spelled by the grid's seven axes alone (no conduction, kmean, gradh)."""
        return self.conduction is None and not self.kmean and not self.gradh

    def as_dict(self) -> dict:
        """The grid's seven axes (``AXES``) of this id."""
        return {a: getattr(self, a) for a in AXES}


def parse(text: str) -> CaseId:
    """The parts of a case id; :class:`CaseIdError` names the format when it does not read as one."""
    m = CASE_ID_RE.match(text)
    if m is None:
        raise CaseIdError(f"case id {text!r} does not read as {FORMAT} (SPEC §10), "
                          "e.g. erf-const-eos_damping-refine-g1.01-inviscid")
    return CaseId(kernel=m["kernel"], adaptive=m["adaptive"], dissipation=m["dissipation"],
                  refine=m["refine"] is not None, xsph=m["xsph"] is not None, gamma=m["gamma"],
                  viscosity=m["viscosity"], conduction=m["conduction"], kmean=m["kmean"] is not None,
                  gradh=m["gradh"] is not None)


def gamma_tag(gamma: float) -> str:
    """γ as the case ids write it: 5/3 -> 1.667, 1.1 -> 1.1, 1.01 -> 1.01."""
    return f"{round(gamma, 3):g}"


def of_scene(scene: dict) -> CaseId:
    """The case id of a resolved scene's physics."""
    ph = scene["physics"]
    visc = ph.get("viscosity", {}).get("model", "none")
    if visc == "none":
        viscosity = "inviscid"
    elif visc == "turbulent":
        viscosity = f"ns{ph['viscosity']['m_shear']:.0e}"  # 2e-05, as SPEC §10 writes it
    else:
        viscosity = f"nu{ph['viscosity']['nu_shear']:g}"
    cond = ph.get("conduction", {}).get("model", "none")
    conduction = None
    if cond == "constant":
        conduction = f"condk{ph['conduction']['kappa']:g}"
    elif cond == "viscous":
        conduction = "condvisc"
    asph = ph.get("asph", {})
    return CaseId(kernel=ph["kernel"], adaptive=ADAPTIVE_TAG[ph["adaptive"]], dissipation=ph["dissipation"],
                  refine=bool(ph.get("refine")), xsph=bool(ph.get("xsph")), gamma=gamma_tag(ph["gamma"]),
                  viscosity=viscosity, conduction=conduction,
                  kmean=asph.get("symmetrisation", "h_mean") == "kernel_mean", gradh=bool(asph.get("grad_h", False)))


def case_id(scene: dict) -> str:
    """The case id of a resolved scene (what its ``name`` is in the grid, SPEC §10)."""
    return str(of_scene(scene))


# -- the accuracy-cost study's names -----------------------------------------------------------
def choice_id(kernel: str, adaptive: str, dissipation: str, refine: bool = False) -> str:
    """``{kernel}-{const|asph}-{dissipation}[-refine]`` of a choice (``adaptive`` as a scene writes it)."""
    return CaseId(kernel, ADAPTIVE_TAG[adaptive], dissipation, refine=refine).choice


def parse_choice(text: str) -> CaseId:
    """A choice id read as the head of a case id (gamma and viscosity left at their defaults)."""
    m = CHOICE_RE.match(text)
    if m is None or m["adaptive"] not in ADAPTIVE_MODE:
        raise CaseIdError(f"choice {text!r} does not read as {{kernel}}-{{const|asph}}-{{dissipation}}[-refine]")
    return CaseId(m["kernel"], m["adaptive"], m["dissipation"], refine=m["refine"] is not None)


def case_of_choice(choice: str, gamma: str, viscosity: str = "inviscid") -> str:
    """The grid's case id that runs an accuracy-cost choice in the binary at ``gamma`` (a tag)."""
    c = parse_choice(choice)
    return str(CaseId(c.kernel, c.adaptive, c.dissipation, refine=c.refine, gamma=gamma, viscosity=viscosity))


def format_resolution(resolution) -> str:
    """A resolution (particles per unit length) as names spell it: ``200``, ``33``, ``71.5``."""
    return f"{float(resolution):g}"


def job_name(choice: str, problem: str, resolution) -> str:
    """The run name of an accuracy-cost job: ``ac-{choice}-{problem}-{resolution}``."""
    return f"ac-{choice}-{problem}-{format_resolution(resolution)}"


def parse_job_name(text: str) -> tuple[str, str, str]:
    """``(choice, problem, resolution label)`` of a job's run name."""
    m = JOB_RE.match(text)
    if m is None:
        raise CaseIdError(f"{text!r} does not read as ac-{{choice}}-{{problem}}-{{resolution}}")
    parse_choice(m["choice"])
    return m["choice"], m["problem"], m["resolution"]


def bench_name(choice: str) -> str:
    """The run name of the accuracy-cost benchmark's simulation of a choice."""
    return f"bench-{choice}"
