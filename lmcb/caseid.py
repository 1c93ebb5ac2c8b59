"""Case ids (SPEC §10): every physics option of a scene is spelled out in its id.

    {kernel}-{adaptive}-{dissipation}[-refine][-xsph]-g{gamma}-{viscosity}[-{conduction}]

adaptive is ``const`` or ``asph``; gamma is written 1.667, 1.1, 1.01; viscosity is
``inviscid``, ``ns{M}`` (turbulent) or ``nu{nu}`` (constant); conduction, off in the paper's grid,
adds ``condk{kappa}`` (constant) or ``condvisc`` (D.29) only when it is on, so the grid's ids are
SPEC §10's. The ASPH options add ``kmean`` (C.8's kernel average, ``physics.asph.symmetrisation:
kernel_mean``) and ``gradh`` (the grad-h form C.11-C.13, ``physics.asph.grad_h: true``), last and only
when on, for the same reason:

    ...-g{gamma}-{viscosity}[-{conduction}][-kmean][-gradh]
"""
from __future__ import annotations

ADAPTIVE_TAG = {"constant": "const", "asph": "asph"}


def gamma_tag(gamma: float) -> str:
    """γ as the case ids write it: 5/3 -> 1.667, 1.1 -> 1.1, 1.01 -> 1.01."""
    return f"{round(gamma, 3):g}"


def case_id(scene: dict) -> str:
    """The case id of a resolved scene's physics."""
    ph = scene["physics"]
    parts = [ph["kernel"], ADAPTIVE_TAG[ph["adaptive"]], ph["dissipation"]]
    if ph.get("refine"):
        parts.append("refine")
    if ph.get("xsph"):
        parts.append("xsph")
    parts.append("g" + gamma_tag(ph["gamma"]))
    visc = ph.get("viscosity", {}).get("model", "none")
    if visc == "none":
        parts.append("inviscid")
    elif visc == "turbulent":
        parts.append(f"ns{ph['viscosity']['m_shear']:.0e}")  # 2e-05, as SPEC §10 writes it
    else:
        parts.append(f"nu{ph['viscosity']['nu_shear']:g}")
    cond = ph.get("conduction", {}).get("model", "none")
    if cond == "constant":
        parts.append(f"condk{ph['conduction']['kappa']:g}")
    elif cond == "viscous":
        parts.append("condvisc")
    asph = ph.get("asph", {})
    if asph.get("symmetrisation", "h_mean") == "kernel_mean":
        parts.append("kmean")
    if asph.get("grad_h", False):
        parts.append("gradh")
    return "-".join(parts)
