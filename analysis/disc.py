"""Disc diagnostics of binary snapshots (SPEC §8 [decision] definitions).

- Disc particles: inside the primary's Roche lobe, Phi(r) < Phi(L1) and x < x_L1.
- Specific angular momentum about the primary, in the inertial frame:
  j_z = x v_y - y v_x + Omega (x^2 + y^2) (velocities are stored in the rotating frame).
- Keplerian value at radius r: sqrt(G M1 r).
"""
from __future__ import annotations

import numpy as np

from lmcb.engine.binary import Binary
from lmcb.engine.physics.external import roche_potential_array


def disc_mask(pos: np.ndarray, binary: Binary) -> np.ndarray:
    """Boolean mask of the particles inside the primary's Roche lobe."""
    n = pos.shape[0]
    phi = np.empty(n)
    roche_potential_array(np.ascontiguousarray(pos, dtype=float), n, binary.m1, binary.m2, binary.separation,
                          binary.omega, phi)
    return (phi < binary.phi_l1) & (pos[:, 0] < binary.l1)


def specific_angular_momentum(pos: np.ndarray, vel: np.ndarray, omega: float) -> np.ndarray:
    """Inertial-frame j_z about the primary (origin) of rotating-frame positions and velocities."""
    x, y = pos[:, 0], pos[:, 1]
    return x * vel[:, 1] - y * vel[:, 0] + omega * (x * x + y * y)


def kepler_check(pos: np.ndarray, vel: np.ndarray, binary: Binary) -> dict:
    """Mean j_z of the disc particles against the Keplerian sqrt(M1 r) at their mean cylindrical radius."""
    mask = disc_mask(pos, binary)
    if not mask.any():
        return {"n_disc": 0, "j_mean": float("nan"), "r_mean": float("nan"), "j_kepler": float("nan"),
                "ratio": float("nan")}
    j = specific_angular_momentum(pos[mask], vel[mask], binary.omega)
    r_xy = np.hypot(pos[mask, 0], pos[mask, 1])
    r_mean = float(r_xy.mean())
    j_k = float(np.sqrt(binary.m1 * r_mean))
    return {"n_disc": int(mask.sum()), "j_mean": float(j.mean()), "r_mean": r_mean, "j_kepler": j_k,
            "ratio": float(j.mean()) / j_k}
