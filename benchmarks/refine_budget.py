"""What the refinements (A.37, A.39) do to a disc's energy and angular-momentum budgets.

The symmetric pair forces of A.10-A.11 conserve energy and angular momentum pair by pair: on any
particle state, sum_i m_i (v_i . a_i + deps_i/dt) = 0 and sum_i m_i r_i x a_i = 0 to round-off
(a_i the hydrodynamic acceleration, gravity and the frame's forces aside). The difference gradient of
A.39 does not: the pair (i, j) pushes both particles the same way, and the budgets close only as far
as sum_j V_j grad_i W_ij = 0, i.e. as far as the particles are ordered. The refinements' conservative
force (``refine_gradient: conservative``) closes both again. This script evaluates the three forms on
the particles of a run's snapshots and prints, per snapshot,

- the energy the forces create per unit time, sum_i m_i (v_i . a_i + deps_i/dt), as a fraction of the
  thermal energy's turnover sum_i m_i |deps_i/dt| and as the time in which it would create the
  thermal energy in the domain (E_th / rate);
- the torque's time scale on the inner disc (r_xy < 0.2): L_z / (sum_i m_i (r_i x a_i)_z), negative
  when the torque drains the disc's rotation.

With ``--switch-on SPAN --out DIR`` the run's last checkpoint (a disc grown with the symmetric forms)
is first continued for SPAN time units with the refinements switched on (``--gradient``: A.39 as
written unless asked), into DIR (resumed if it is there), and DIR's snapshots are evaluated after the
run's last one: whether A.39 itself, on a well-resolved disc, drives the budgets apart.

    python benchmarks/refine_budget.py RUN_DIR [--snapshots 3,4,5] [--switch-on 1 --out DIR [--gradient G]]
        [--publish FILE:BLOCK]
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

#: The inner disc of the torque's time scale [r0]: inside the paper's Keplerian range (C9, 0.1-0.2).
INNER_R = 0.2
#: The force forms evaluated on each state: (label, physics.refine, physics.refine_gradient).
FORMS = (("symmetric (A.10-A.11)", False, "conservative"),
         ("A.39 difference (refine_gradient: a39)", True, "a39"),
         ("conservative (refine_gradient: conservative)", True, "conservative"))


def budgets(ph, fields) -> dict:
    """The energy-creation rate and the inner disc's torque of one particle state under ``ph``."""
    from lmcb.engine.particles import Particles
    from lmcb.engine.scheme import Scheme

    pos, vel, m = fields["Coordinates"], fields["Velocities"], fields["Masses"]
    eps = fields["InternalEnergy"]
    n = len(m)
    p = Particles(n, effects=ph.effects())
    p.add(pos, vel, m, fields["SmoothingLength"], fields["Density"], eps)
    p.vpred[:n] = vel
    p.epred[:n] = eps
    scheme = Scheme(ph, capacity=p.capacity)
    scheme.derivatives(p)
    scheme.forces(p)
    acc, de = p.acc[:n], p.deint[:n]
    created = float(np.sum(m * (np.einsum("ij,ij->i", vel, acc) + de)))
    inner = np.hypot(pos[:, 0], pos[:, 1]) < INNER_R
    torque = float(np.sum((m * (pos[:, 0] * acc[:, 1] - pos[:, 1] * acc[:, 0]))[inner]))
    lz = float(np.sum((m * (pos[:, 0] * vel[:, 1] - pos[:, 1] * vel[:, 0]))[inner]))
    e_th = float(np.sum(m * eps))
    return {"n": n, "nn": float(np.median(p.nnb[:n])), "created": created,
            "fraction": created / float(np.sum(m * np.abs(de))),
            "creation_time": e_th / created if created else np.inf,
            "torque_time": lz / torque if torque else np.inf}


def switch_on(run_dir: Path, span: float, out: Path, gradient: str = "a39") -> Path:
    """Continue ``run_dir``'s checkpoint for ``span`` with ``physics.refine: true`` and ``gradient``
    into ``out``."""
    from bench_block_steps import _continue_from

    from lmcb.engine import scene as scene_mod
    from lmcb.engine.run import Run

    scene = scene_mod.load_yaml((run_dir / "scene.yaml").read_text())
    scene["physics"]["refine"] = True
    scene["physics"]["refine_gradient"] = gradient
    scene["name"] = f"{scene['name']}-refine-switched-on"
    scene = scene_mod.validate(scene)
    resume = (out / "checkpoint.h5").exists()
    if not resume:
        _continue_from(run_dir, scene, span, out)
    record = Run(scene_mod.validate(scene_mod.load_yaml((out / "scene.yaml").read_text())) if resume else scene,
                 out, resume=True).execute()
    if record["status"] != "completed":
        raise SystemExit(f"the continuation of {run_dir} stopped: {record['status']} ({record.get('error')})")
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--snapshots", help="comma-separated snapshot numbers (default: all)")
    parser.add_argument("--switch-on", type=float, metavar="SPAN",
                        help="first continue the run for SPAN with the refinements on (needs --out)")
    parser.add_argument("--out", type=Path, help="the continuation's run directory")
    parser.add_argument("--gradient", choices=("a39", "conservative"), default="a39",
                        help="the continuation's refine_gradient (default: a39, A.39 as written)")
    parser.add_argument("--publish", metavar="FILE:BLOCK", help="write benchmarks/results/BLOCK.md and the "
                        "generated block BLOCK of FILE")
    args = parser.parse_args(argv)
    if args.switch_on is not None and args.out is None:
        parser.error("--switch-on needs --out DIR")
    from lmcb.engine import scene as scene_mod
    from lmcb.engine.assemble import physics_from_scene
    from lmcb.engine.snapshots import list_snapshots, read_snapshot

    scene = scene_mod.validate(scene_mod.load_yaml((args.run_dir / "scene.yaml").read_text()))
    ph = physics_from_scene(scene)
    snaps = list_snapshots(args.run_dir)
    if args.snapshots:
        wanted = {int(k) for k in args.snapshots.split(",")}
        snaps = [s for i, s in enumerate(snaps) if i in wanted]
    if args.switch_on is not None:
        snaps = snaps[-1:] + list_snapshots(switch_on(args.run_dir, args.switch_on, args.out, args.gradient))
    origin = (f", continued with the refinements switched on from t = {read_snapshot(snaps[0])['header']['Time']:.3g}"
              if args.switch_on is not None else "")
    ran = f"refine_gradient: {ph.refine_gradient}" if ph.refine else "refine = False"
    lines = [f"Particles of `{args.run_dir.name}` (ran with {ran}{origin}); each snapshot's state "
             "evaluated by each force form.", "",
             "| t | N | median neighbours | form | energy created / sum m abs(deps/dt) | "
             "E_th / creation rate | inner-disc L_z / torque |",
             "|---:|---:|---:|---|---:|---:|---:|"]
    for path in snaps:
        snap = read_snapshot(path)
        for form, refine, gradient in FORMS:
            b = budgets(replace(ph, refine=refine, refine_gradient=gradient), snap["fields"])
            lines.append(f"| {snap['header']['Time']:.3g} | {b['n']} | {b['nn']:.0f} | {form} | {b['fraction']:.2g} | "
                         f"{b['creation_time']:.3g} | {b['torque_time']:.3g} |")
            print(lines[-1], flush=True)
    if args.publish:
        from publishing import publish

        publish(args.publish, lines, "refine_budget.py", sys.argv[1:] if argv is None else argv,
                "one evaluation of each form per snapshot")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
