"""Verification measures: Sod and Sedov-Taylor snapshots against their exact solutions.

``lmcb.study.verification.run_verification`` runs the verification scenes; this module measures
their snapshots against the exact solutions of ``lmcb.exact``, draws them and writes the summary
(Table A.1 and Figs. A.40/A.41 come from ``lmcb.analysis.kernel_products``).

Measures
--------
- Sod: L1 norms of rho, v and p against the exact Riemann solution on |x - x0| < 0.5.
- Sedov: the shock radius is where the radially binned mean density, outside its peak,
  falls half-way from the peak to the ambient value (a kernel-smoothed step has its
  half-height at the step); the density peak's own radius is reported beside it.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from lmcb.engine.snapshots import read_snapshot
from lmcb.exact import riemann, sedov

def _sorted_1d(snapshot: dict):
    f = snapshot["fields"]
    x = f["Coordinates"][:, 0]
    order = np.argsort(x)
    return x[order], {k: (v[order] if v.ndim == 1 else v[order, 0]) for k, v in f.items()}


def sod_errors(path, window: float = 0.5) -> dict:
    """L1 errors of rho, v, p of a shock-tube snapshot against the exact solution (Toro ch. 4)."""
    snap = read_snapshot(path)
    import yaml

    scene = yaml.safe_load(snap["config_yaml"])
    ic = scene["initial_conditions"]
    gamma = scene["physics"]["gamma"]
    t = snap["header"]["Time"]
    x, f = _sorted_1d(snap)
    left = (ic["left"]["rho"], ic["left"]["v"], ic["left"]["p"])
    right = (ic["right"]["rho"], ic["right"]["v"], ic["right"]["p"])
    exact = riemann.sample(x, t, left=left, right=right, gamma=gamma, x0=ic["x0"])
    inside = np.abs(x - ic["x0"]) < window
    return {
        "time": t,
        "n": int(x.size),
        "L1_rho": float(np.mean(np.abs(f["Density"][inside] - exact["rho"][inside]))),
        "L1_v": float(np.mean(np.abs(f["Velocities"][inside] - exact["u"][inside]))),
        "L1_p": float(np.mean(np.abs(f["Pressure"][inside] - exact["p"][inside]))),
        "min_eint": float(f["InternalEnergy"].min()),
        "finite": bool(np.isfinite(f["Density"]).all() and np.isfinite(f["Velocities"]).all()),
    }


def sedov_shock(path, nbins: int = 50) -> dict:
    """Shock radius (half-height estimator), peak radius and exact radius of a Sedov snapshot."""
    import yaml

    snap = read_snapshot(path)
    scene = yaml.safe_load(snap["config_yaml"])
    ic = scene["initial_conditions"]
    f = snap["fields"]
    t = snap["header"]["Time"]
    r = np.linalg.norm(f["Coordinates"], axis=1)
    rho = f["Density"]
    edges = np.linspace(0.0, 0.5 * ic["box"], nbins + 1)
    centres = 0.5 * (edges[1:] + edges[:-1])
    idx = np.clip(np.digitize(r, edges) - 1, 0, nbins - 1)
    counts = np.bincount(idx, minlength=nbins)
    mean = np.bincount(idx, weights=rho, minlength=nbins) / np.maximum(counts, 1)
    k = int(np.argmax(mean))
    half = 0.5 * (mean[k] + ic["rho"])
    j = k
    while j + 1 < nbins and mean[j + 1] > half:
        j += 1
    j1 = min(j + 1, nbins - 1)
    frac = (half - mean[j]) / (mean[j1] - mean[j]) if mean[j1] != mean[j] else 0.0
    r_half = centres[j] + frac * (centres[j1] - centres[j])
    gamma = scene["physics"]["gamma"]
    r_exact = sedov.shock_radius(t, ic["energy"], ic["rho"], gamma)
    m = f["Masses"]
    energy = float(np.sum(m * (0.5 * np.sum(f["Velocities"] ** 2, axis=1) + f["InternalEnergy"])))
    return {"time": t, "r_shock": float(r_half), "r_peak": float(centres[k]), "r_exact": float(r_exact),
            "rho_peak": float(mean[k]), "rho_peak_exact": (gamma + 1) / (gamma - 1) * ic["rho"],
            "energy": energy, "profile_r": centres, "profile_rho": mean}


def plot_sod(runs: list, path: Path) -> None:
    """Density, velocity and pressure of each ``(label, snapshot path)`` beside the exact solution."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(runs), 3, figsize=(12, 3.2 * len(runs)), squeeze=False)
    for row, (label, snap_path) in zip(axes, runs):
        snap = read_snapshot(snap_path)
        import yaml

        scene = yaml.safe_load(snap["config_yaml"])
        ic = scene["initial_conditions"]
        x, f = _sorted_1d(snap)
        xe = np.linspace(-0.5, 0.5, 2001)
        exact = riemann.sample(xe, snap["header"]["Time"], left=(ic["left"]["rho"], ic["left"]["v"], ic["left"]["p"]),
                               right=(ic["right"]["rho"], ic["right"]["v"], ic["right"]["p"]),
                               gamma=scene["physics"]["gamma"], x0=ic["x0"])
        for ax, key, ekey, name in zip(row, ("Density", "Velocities", "Pressure"), ("rho", "u", "p"),
                                       ("density", "velocity", "pressure")):
            ax.plot(x, f[key], ".", ms=2, label=f"SPH ({label})")
            ax.plot(xe, exact[ekey], "k-", lw=1, label="exact")
            ax.set_xlim(-0.5, 0.5)
            ax.set_xlabel("x")
            ax.set_ylabel(name)
        row[0].legend(fontsize=7)
    fig.tight_layout()
    _save(fig, path)


def plot_sedov(shock: dict, path: Path) -> None:
    """The binned density of a :func:`sedov_shock` result against the exact shock radius."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(shock["profile_r"], shock["profile_rho"], "o-", ms=3, label="SPH, binned mean")
    ax.axvline(shock["r_exact"], color="k", ls="--", label=f"exact shock R = {shock['r_exact']:.3f}")
    ax.axvline(shock["r_shock"], color="C1", ls=":", label=f"SPH half-height R = {shock['r_shock']:.3f}")
    ax.axhline(shock["rho_peak_exact"], color="grey", lw=0.8, label="exact post-shock density")
    ax.set_xlabel("r")
    ax.set_ylabel("density")
    ax.set_title(f"Sedov-Taylor blast, t = {shock['time']:.3g}")
    ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, path)


def _save(fig, path: Path) -> None:
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)
    import matplotlib.pyplot as plt

    plt.close(fig)


def write_summary(summary: dict, out) -> None:
    """``summary.json`` and ``summary.md`` of the verification runs in ``out``."""
    out = Path(out)
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    (out / "summary.md").write_text(markdown(summary))


def markdown(summary: dict) -> str:
    """The verification summary as Markdown: the Sod table and the Sedov paragraph."""
    lines = ["# Verification summary", "", "## Sod shock tube (t = 0.2, L1 on |x| < 0.5)", "",
             "| gamma | particles / length | L1 rho | L1 v | L1 p | min eps | wall s |", "|---|---|---|---|---|---|---|"]
    for e in summary["sod"]:
        lines.append(f"| {e['gamma']:.4g} | {e['n_per_length']} | {e['L1_rho']:.4g} | {e['L1_v']:.4g} | "
                     f"{e['L1_p']:.4g} | {e['min_eint']:.4g} | {e['wall_s']:.1f} |")
    s = summary["sedov"]
    lines += ["", "## Sedov-Taylor blast (3D)", "",
              f"t = {s['time']:.3g}: shock radius {s['r_shock']:.4f} (half-height) vs exact {s['r_exact']:.4f} "
              f"({100 * (s['r_shock'] / s['r_exact'] - 1):+.1f} %); density peak at {s['r_peak']:.4f}, "
              f"peak {s['rho_peak']:.3f} vs {s['rho_peak_exact']:.3f} exact; total energy {s['energy']:.5f} (E = 1).", ""]
    return "\n".join(lines)
