"""The per-particle datasets of a snapshot: their units metadata, and the checks that turn input arrays into them.

:data:`FIELD_SPECS` names every dataset the engine writes, with its description, its cgs unit and the
exponents of the code units it carries (:func:`cgs_factor`); :data:`REQUIRED_FIELDS` are the ones every
snapshot holds.  ``_prepare_fields`` checks a writer's arrays against them (dtypes, shapes, one
particle count) before any file is created.  The file layout itself: :mod:`lmcb.engine.snapshots`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np


@dataclass(frozen=True)
class FieldSpec:
    """Metadata of one per-particle dataset.

    Parameters
    ----------
    description : str
        Human-readable meaning, stored as the ``description`` attribute.
    units : str
        cgs unit obtained after multiplying by the conversion factor.
    dims : tuple of int
        Exponents ``(length, mass, time)`` of the code units in the quantity;
        the cgs factor is ``length_cm**a * mass_g**b * time_s**c``.
    dtype : numpy dtype-like
        Stored dtype.  Integer dtypes require integer input.
    vector : bool
        True for ``N x d`` arrays (``d <= 3``) stored as ``N x 3``.
    """

    description: str
    units: str
    dims: tuple[int, int, int]
    dtype: Any = np.float64
    vector: bool = False


# Dimensionless quantities: IDs, counts, switches.
_NODIM = (0, 0, 0)

FIELD_SPECS: dict[str, FieldSpec] = {
    "ParticleIDs": FieldSpec("Unique particle identifier", "1", _NODIM, np.int64),
    "Coordinates": FieldSpec("Particle positions", "cm", (1, 0, 0), vector=True),
    "Velocities": FieldSpec("Particle velocities", "cm/s", (1, 0, -1), vector=True),
    "Masses": FieldSpec("Particle masses", "g", (0, 1, 0)),
    "Density": FieldSpec("SPH mass density", "g/cm^3", (-3, 1, 0)),
    "InternalEnergy": FieldSpec(
        "Specific thermal energy (per unit mass)", "erg/g", (2, 0, -2)
    ),
    "SmoothingLength": FieldSpec("SPH smoothing length h", "cm", (1, 0, 0)),
    "Pressure": FieldSpec("Thermal pressure", "erg/cm^3", (-1, 1, -2)),
    "NeighbourCount": FieldSpec(
        "Number of neighbours within the kernel support", "1", _NODIM, np.int32
    ),
    # Optional arrays the engine is known to produce.
    "Alpha": FieldSpec("Artificial viscosity coefficient alpha", "1", _NODIM),
    "VelocityDivergence": FieldSpec("SPH velocity divergence", "1/s", (0, 0, -1)),
    "Accelerations": FieldSpec(
        "Particle accelerations", "cm/s^2", (1, 0, -2), vector=True
    ),
    "InternalEnergyRate": FieldSpec(
        "Rate of change of the specific thermal energy", "erg/(g s)", (2, 0, -3)
    ),
    "SoundSpeed": FieldSpec("Adiabatic sound speed", "cm/s", (1, 0, -1)),
    "BalsaraSwitch": FieldSpec("Balsara shear-viscosity limiter", "1", _NODIM),
    "Potential": FieldSpec("Specific gravitational potential", "erg/g", (2, 0, -2)),
    "TimeSteps": FieldSpec("Individual particle time step", "s", (0, 0, 1)),
}

REQUIRED_FIELDS: tuple[str, ...] = (
    "ParticleIDs",
    "Coordinates",
    "Velocities",
    "Masses",
    "Density",
    "InternalEnergy",
    "SmoothingLength",
    "Pressure",
    "NeighbourCount",
)
# GADGET stores particle numbers as 32-bit words; beyond that the HighWord
# bookkeeping would be needed, which no run of this engine approaches.
_MAX_PARTICLES = 2**32 - 1


def cgs_factor(dims: tuple[int, int, int], units: Mapping[str, float]) -> float:
    """Return the factor converting a code-unit value of ``dims`` to cgs.

    Parameters
    ----------
    dims : tuple of int
        Exponents ``(length, mass, time)``.
    units : mapping
        ``length_cm``, ``mass_g`` and ``time_s`` of the code units.

    Returns
    -------
    float
    """
    a, b, c = dims
    return float(units["length_cm"] ** a * units["mass_g"] ** b * units["time_s"] ** c)


def _as_integer(name: str, arr: np.ndarray, dtype: Any) -> np.ndarray:
    # A silent float->int cast would truncate, and an int64->int32 cast
    # would wrap: both would corrupt IDs or counts without any sign.
    if arr.dtype.kind not in "iu":
        raise ValueError(f"field {name!r} must have an integer dtype, got {arr.dtype}")
    info = np.iinfo(dtype)
    if arr.size and (arr.min() < info.min or arr.max() > info.max):
        raise ValueError(f"field {name!r} has values outside the range of {np.dtype(dtype)}")
    return np.ascontiguousarray(arr, dtype=dtype)


def _as_float(name: str, arr: np.ndarray) -> np.ndarray:
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"field {name!r} must be real numeric, got dtype {arr.dtype}")
    return np.ascontiguousarray(arr, dtype=np.float64)


def _pad_vector(name: str, arr: np.ndarray, dimension: int) -> np.ndarray:
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or not 1 <= arr.shape[1] <= 3:
        raise ValueError(
            f"field {name!r} must have shape (N,) or (N, d) with d <= 3, got {arr.shape}"
        )
    if arr.shape[1] < dimension:
        raise ValueError(
            f"field {name!r} has {arr.shape[1]} columns but the run is {dimension}-dimensional"
        )
    if arr.shape[1] == 3:
        return arr
    padded = np.zeros((arr.shape[0], 3), dtype=arr.dtype)
    padded[:, : arr.shape[1]] = arr
    return padded


def _prepare_field(name: str, value: Any, spec: FieldSpec, dimension: int) -> np.ndarray:
    arr = np.asarray(value)
    if np.issubdtype(np.dtype(spec.dtype), np.integer):
        arr = _as_integer(name, arr, spec.dtype)
    else:
        arr = _as_float(name, arr)
    if spec.vector:
        return _pad_vector(name, arr, dimension)
    if arr.ndim != 1:
        raise ValueError(f"field {name!r} must be one-dimensional (N,), got shape {arr.shape}")
    return arr


def _prepare_fields(
    fields: Mapping[str, Any],
    dimension: int,
    field_specs: Mapping[str, FieldSpec],
) -> tuple[dict[str, np.ndarray], dict[str, FieldSpec], int]:
    missing = [k for k in REQUIRED_FIELDS if k not in fields]
    if missing:
        raise ValueError(
            f"snapshot fields missing required key(s) {missing}; "
            f"required fields are {list(REQUIRED_FIELDS)}"
        )
    specs = {**FIELD_SPECS, **field_specs}
    unknown = sorted(k for k in fields if k not in specs)
    if unknown:
        # Writing a dataset without knowing its units would give it a wrong
        # cgs factor, which downstream analysis would trust.
        raise ValueError(
            f"no unit metadata for field(s) {unknown}; known fields are "
            f"{sorted(specs)}; pass a FieldSpec for each through field_specs"
        )
    arrays = {name: _prepare_field(name, fields[name], specs[name], dimension) for name in fields}
    lengths = {name: arr.shape[0] for name, arr in arrays.items()}
    n = lengths["ParticleIDs"]
    if any(length != n for length in lengths.values()):
        raise ValueError(f"snapshot fields disagree on the particle count N: {lengths}")
    if n > _MAX_PARTICLES:
        raise ValueError(f"{n} particles exceed the 32-bit GADGET particle count")
    return arrays, {name: specs[name] for name in arrays}, n
