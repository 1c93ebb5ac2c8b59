"""Run the verification scenes: Sod at three resolutions for gamma = 1.4 and 5/3, Sedov-Taylor in 3D.

``run_verification(out, scenes)`` runs each scene into ``out``, measures the final snapshots against the
exact solutions (``lmcb.analysis.verification``) and writes the figures and the summary.
"""
from __future__ import annotations

import logging
import time
from pathlib import Path

from lmcb.analysis.verification import markdown, plot_sedov, plot_sod, sedov_shock, sod_errors, write_summary
from lmcb.engine.run import run_scene
from lmcb.engine.snapshots import list_snapshots

log = logging.getLogger("lmcb.verify")
SOD_RESOLUTIONS = (200, 400, 800)
SOD_GAMMAS = (1.4, 5.0 / 3.0)


def run_verification(out, scenes, quick: bool = False) -> dict:
    """Run the verification scenes of the folder ``scenes`` (``sod.yaml``, ``sedov.yaml``) into
    ``out`` and write figures plus ``summary.json``/``.md``."""
    out, scenes = Path(out), Path(scenes)
    out.mkdir(parents=True, exist_ok=True)
    summary = {"sod": [], "sedov": None}
    resolutions = SOD_RESOLUTIONS[:1] if quick else SOD_RESOLUTIONS
    sod_plots = []
    for gamma in SOD_GAMMAS:
        for n in resolutions:
            label = f"g{gamma:.4g}-n{n}"
            run_dir = out / f"sod-{label}"
            t0 = time.perf_counter()
            record = run_scene(scenes / "sod.yaml", run_dir,
                               overrides=[("physics.gamma", gamma), ("initial_conditions.n_per_length", n)],
                               force=True)  # `lmcb verify` owns its run directories
            final = list_snapshots(run_dir)[-1]
            err = sod_errors(final)
            err.update(gamma=gamma, n_per_length=n, status=record["status"], wall_s=time.perf_counter() - t0)
            summary["sod"].append(err)
            log.info("Sod gamma=%.4g n=%d: L1 rho %.4g v %.4g p %.4g", gamma, n, err["L1_rho"], err["L1_v"], err["L1_p"])
        sod_plots.append((f"gamma = {gamma:.4g}, n = {resolutions[-1]}", final))
    plot_sod(sod_plots, out / "sod.png")
    record = run_scene(scenes / "sedov.yaml", out / "sedov",
                       overrides=[("initial_conditions.n_side", 24)] if quick else [], force=True)
    shock = sedov_shock(list_snapshots(out / "sedov")[-1])
    plot_sedov(shock, out / "sedov.png")
    summary["sedov"] = {k: v for k, v in shock.items() if not k.startswith("profile")}
    summary["sedov"].update(status=record["status"], wall_s=record["wall_s"])
    write_summary(summary, out)
    print(f"verification written to {out}: sod.png, sedov.png, summary.md")
    print(markdown(summary))
    return summary
