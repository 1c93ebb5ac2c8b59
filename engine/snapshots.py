"""HDF5 particle snapshots in GADGET-HDF5 layout.

Snapshots follow the GADGET-HDF5 naming so that generic readers (the yt
Gadget frontend, pynbody) open them without a custom loader.  One file holds
one output time of the gas particles::

    /Header      attributes
        Time (float64), Step (int64), Dimension (int32: 1, 2 or 3),
        NumPart_ThisFile, NumPart_Total, NumPart_Total_HighWord
            (uint32[6]; gas in slot 0, all other slots 0),
        MassTable (float64[6] zeros: every particle carries its own mass),
        BoxSize (float64), Redshift = 0.0, NumFilesPerSnapshot = 1,
        Flag_Entropy_ICs = 0, Omega0 = 0.0, OmegaLambda = 0.0,
        HubbleParam = 1.0, Time_GYR (Time in Julian Gyr, EAGLE's name: pynbody
        takes the snapshot time from it), CaseId (str), CodeVersion (str)
    /Units       attributes
        length_cm, mass_g, time_s (float64) -- the code units in cgs, plus the
        GADGET aliases UnitLength_in_cm, UnitMass_in_g,
        UnitVelocity_in_cm_per_s, UnitTime_in_s, UnitEnergy_in_cgs (pynbody
        reads them; yt's Gadget frontend takes them through
        ``yt.load(path, unit_base=...)``, see lmcb.engine.export.yt_load_kwargs)
    /Config      attribute yaml (str): the resolved scene
    /PartType0   datasets, all of length N = NumPart_ThisFile[0]
        ParticleIDs (int64), Coordinates and Velocities (float64, N x 3; lower
        dimensional input is padded with zero columns), Masses, Density,
        InternalEnergy (specific thermal energy), SmoothingLength, Pressure
        (float64), NeighbourCount (int32), and optional arrays such as Alpha
        or VelocityDivergence.

Stored values are dimensionless multiples of the code units.  Every dataset
carries ``description``, ``units`` (the cgs unit the factor converts to) and
``cgs_conversion_factor`` (multiply the stored value by it to get cgs); the
factor is repeated under SWIFT's attribute name
``Conversion factor to CGS (not including cosmological corrections)`` together
with SWIFT's ``U_L``/``U_M``/``U_t exponent`` attributes, and under the EAGLE
names pynbody parses: ``VarDescription`` (e.g. ``U_L^-3 U_M^1 [g/cm^3]``),
``CGSConversionFactor`` and ``aexp-scale-exponent`` = ``h-scale-exponent`` = 0
(no cosmological scaling), so that pynbody gives every array its units.

Files are written atomically (temporary file in the same directory, then
``os.replace``), so a reader never sees a half-written snapshot under its
final name, and a crash mid-write leaves any previous file untouched.
"""

from __future__ import annotations

import math
import operator
import os
import re
import uuid
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from lmcb.engine.atomic import write_hdf5_atomic

__all__ = [
    "FieldSpec",
    "FIELD_SPECS",
    "REQUIRED_FIELDS",
    "SnapshotError",
    "cgs_factor",
    "list_snapshots",
    "read_snapshot",
    "snapshot_path",
    "to_xarray",
    "write_snapshot",
]


class SnapshotError(RuntimeError):
    """A file is not a readable, complete snapshot in the expected layout."""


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

_UNIT_KEYS = ("length_cm", "mass_g", "time_s")
_SWIFT_FACTOR_ATTR = "Conversion factor to CGS (not including cosmological corrections)"
# Seconds in a Julian gigayear (pynbody's and the IAU's year of 365.25 days).
_GYR_S = 3.15576e16
_SNAP_RE = re.compile(r"^snap_(\d{5,})\.h5$")
# GADGET stores particle numbers as 32-bit words; beyond that the HighWord
# bookkeeping would be needed, which no run of this engine approaches.
_MAX_PARTICLES = 2**32 - 1


# --------------------------------------------------------------------------
# paths
# --------------------------------------------------------------------------


def snapshot_path(outdir: str | os.PathLike, index: int) -> Path:
    """Return the canonical path ``outdir/snapshots/snap_NNNNN.h5``.

    Parameters
    ----------
    outdir : path-like
        Run output directory.
    index : int
        Non-negative snapshot number, zero-padded to 5 digits.

    Returns
    -------
    pathlib.Path
    """
    index = operator.index(index)
    if index < 0:
        raise ValueError(f"snapshot index must be non-negative, got {index}")
    return Path(outdir) / "snapshots" / f"snap_{index:05d}.h5"


def list_snapshots(outdir: str | os.PathLike) -> list[Path]:
    """List the finished snapshots of a run, sorted by index.

    Temporary files of writes in progress (``*.tmp-*``) and any other files
    in ``outdir/snapshots`` are ignored.

    Parameters
    ----------
    outdir : path-like
        Run output directory (the one passed to :func:`snapshot_path`).

    Returns
    -------
    list of pathlib.Path
        Empty when the snapshot directory does not exist.
    """
    snapdir = Path(outdir) / "snapshots"
    if not snapdir.is_dir():
        return []
    found = []
    for entry in snapdir.iterdir():
        match = _SNAP_RE.match(entry.name)
        if match and entry.is_file():
            found.append((int(match.group(1)), entry))
    return [path for _, path in sorted(found)]


# --------------------------------------------------------------------------
# writing
# --------------------------------------------------------------------------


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


def _check_units(units: Mapping[str, float]) -> dict[str, float]:
    if not isinstance(units, Mapping):
        raise TypeError(
            f"units must be a mapping with keys {_UNIT_KEYS}, got {type(units).__name__}"
        )
    missing = [k for k in _UNIT_KEYS if k not in units]
    if missing:
        raise ValueError(f"units is missing {missing}; required keys are {list(_UNIT_KEYS)}")
    checked = {}
    for key in _UNIT_KEYS:
        value = float(units[key])
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f"units[{key!r}] must be a positive finite number, got {units[key]!r}")
        checked[key] = value
    return checked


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


def _header_attrs(
    n: int,
    *,
    time: float,
    step: int,
    dimension: int,
    box_size: float,
    case_id: str,
    code_version: str,
    time_s: float,
) -> dict[str, Any]:
    numpart = np.zeros(6, dtype=np.uint32)
    numpart[0] = n
    return {
        "Time": np.float64(time),
        "Step": np.int64(step),
        "NumPart_ThisFile": numpart,
        "NumPart_Total": numpart.copy(),
        "NumPart_Total_HighWord": np.zeros(6, dtype=np.uint32),
        "MassTable": np.zeros(6, dtype=np.float64),
        "BoxSize": np.float64(box_size),
        "Redshift": np.float64(0.0),
        "NumFilesPerSnapshot": np.int32(1),
        "Flag_Entropy_ICs": np.int32(0),
        "Omega0": np.float64(0.0),
        "OmegaLambda": np.float64(0.0),
        "HubbleParam": np.float64(1.0),
        # pynbody reads the time from Time_GYR (else it computes a cosmic age,
        # meaningless here); yt reads Time.
        "Time_GYR": np.float64(time * time_s / _GYR_S),
        "Dimension": np.int32(dimension),
        "CaseId": case_id,
        "CodeVersion": code_version,
    }


def _units_attrs(units: Mapping[str, float]) -> dict[str, float]:
    length, mass, t = units["length_cm"], units["mass_g"], units["time_s"]
    return {
        "length_cm": length,
        "mass_g": mass,
        "time_s": t,
        # GADGET names: pynbody reads these; yt's Gadget HDF5 frontend does not
        # read this group and takes them only as yt.load(..., unit_base=...).
        # UnitEnergy_in_cgs is what yt derives the specific-energy unit from.
        "UnitLength_in_cm": length,
        "UnitMass_in_g": mass,
        "UnitVelocity_in_cm_per_s": length / t,
        "UnitTime_in_s": t,
        "UnitEnergy_in_cgs": mass * length**2 / t**2,
    }


def _write_dataset(group: h5py.Group, name: str, arr: np.ndarray, spec: FieldSpec, units) -> None:
    # No chunking or compression: contiguous float64 blocks write at disk
    # speed and are read back by any HDF5 tool without filters.
    dset = group.create_dataset(name, data=arr)
    factor = cgs_factor(spec.dims, units)
    dset.attrs["description"] = spec.description
    dset.attrs["units"] = spec.units
    dset.attrs["cgs_conversion_factor"] = factor
    dset.attrs[_SWIFT_FACTOR_ATTR] = factor
    for label, exponent in zip(("U_L", "U_M", "U_t"), spec.dims):
        dset.attrs[f"{label} exponent"] = np.float64(exponent)
    # EAGLE's names, which pynbody parses for the units of each array (and
    # whose zero scale exponents tell it there is no a or h factor).
    dset.attrs["VarDescription"] = _var_description(spec)
    dset.attrs["CGSConversionFactor"] = factor
    dset.attrs["aexp-scale-exponent"] = np.float64(0.0)
    dset.attrs["h-scale-exponent"] = np.float64(0.0)


def _var_description(spec: FieldSpec) -> str:
    # pynbody's parser looks for U_L, U_M, U_T each followed by ^power and
    # checks the product against CGSConversionFactor; nothing else in the
    # text may look like one of its unit tokens.
    terms = [f"{label}^{exponent}" for label, exponent in zip(("U_L", "U_M", "U_T"), spec.dims) if exponent]
    return " ".join(terms + [f"[{spec.units}]"])


def _fill_file(f, header: dict, units: dict, config_yaml: str, arrays, specs) -> None:
    f.create_group("Header").attrs.update(header)
    f.create_group("Units").attrs.update(_units_attrs(units))
    f.create_group("Config").attrs["yaml"] = config_yaml
    part = f.create_group("PartType0")
    for name, arr in arrays.items():
        _write_dataset(part, name, arr, specs[name], units)


def write_snapshot(
    path: str | os.PathLike,
    fields: Mapping[str, Any],
    *,
    time: float,
    step: int,
    dimension: int,
    case_id: str,
    code_version: str,
    config_yaml: str,
    units: Mapping[str, float],
    box_size: float = 0.0,
    field_specs: Mapping[str, FieldSpec] | None = None,
) -> None:
    """Write one snapshot atomically.

    Parameters
    ----------
    path : path-like
        Final file name; missing parent directories are created.
    fields : mapping of str to array_like
        Per-particle arrays keyed by dataset name.  The keys of
        :data:`REQUIRED_FIELDS` must be present; further keys must be in
        :data:`FIELD_SPECS` or ``field_specs``.  ``Coordinates`` and
        ``Velocities`` may be ``N x d`` (or ``(N,)`` for d = 1) and are
        zero-padded to ``N x 3``.  Values are in code units.
    time : float
        Simulation time in code units.
    step : int
        Step number.
    dimension : int
        Spatial dimension of the run, 1, 2 or 3.
    case_id, code_version : str
        Identification stored in the header.
    config_yaml : str
        The resolved scene as YAML text.
    units : mapping
        ``length_cm``, ``mass_g`` and ``time_s`` of the code units; other
        keys are ignored.
    box_size : float, optional
        Periodic box size in code length units, 0 when not periodic.
    field_specs : mapping of str to FieldSpec, optional
        Metadata for optional fields not in :data:`FIELD_SPECS` (or to
        override a description).

    Raises
    ------
    ValueError
        Missing required fields, unknown fields, inconsistent lengths,
        wrong shapes or dtypes, or invalid header values.

    Notes
    -----
    All validation happens before any file is created.  The data go to
    ``<path>.tmp-<pid>-<token>`` in the same directory (so the final rename
    stays on one filesystem and is atomic), which is fsynced and then moved
    over ``path`` with :func:`os.replace`.  On any exception, including
    KeyboardInterrupt, the temporary file is removed and an existing file
    at ``path`` is left as it was.
    """
    path = Path(path)
    dimension = operator.index(dimension)
    if dimension not in (1, 2, 3):
        raise ValueError(f"dimension must be 1, 2 or 3, got {dimension}")
    step = operator.index(step)
    time, box_size = float(time), float(box_size)
    if not math.isfinite(time):
        raise ValueError(f"time must be finite, got {time}")
    if not (math.isfinite(box_size) and box_size >= 0.0):
        raise ValueError(f"box_size must be finite and >= 0, got {box_size}")
    texts = {"case_id": case_id, "code_version": code_version, "config_yaml": config_yaml}
    for label, text in texts.items():
        if not isinstance(text, str):
            raise TypeError(f"{label} must be str, got {type(text).__name__}")
    units = _check_units(units)
    arrays, specs, n = _prepare_fields(fields, dimension, field_specs or {})
    header = _header_attrs(
        n, time=time, step=step, dimension=dimension, box_size=box_size,
        case_id=case_id, code_version=code_version, time_s=units["time_s"],
    )

    path.parent.mkdir(parents=True, exist_ok=True)
    # pid for humans inspecting leftovers, random token so that two threads
    # of one process writing the same snapshot cannot share a temp file.
    # The file is built in memory and written with plain I/O: a full disk
    # raises one OSError naming the snapshot (lmcb.engine.atomic).
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}")
    write_hdf5_atomic(path, lambda f: _fill_file(f, header, units, config_yaml, arrays, specs), tmp=tmp)


# --------------------------------------------------------------------------
# reading
# --------------------------------------------------------------------------


def _to_python(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.ndarray):
        if value.dtype.kind in "SO":
            return [_to_python(v) for v in value.tolist()]
        return value.tolist()
    if isinstance(value, np.generic):
        return _to_python(value.item())
    return value


def _attrs_dict(obj: h5py.HLObject) -> dict[str, Any]:
    return {key: _to_python(obj.attrs[key]) for key in obj.attrs}


def _require_group(f: h5py.File, name: str, path: Path) -> h5py.Group:
    group = f.get(name)
    if not isinstance(group, h5py.Group):
        raise SnapshotError(f"{path}: not a snapshot, group {name!r} is missing")
    return group


def _particle_count(header: dict[str, Any], path: Path) -> int:
    numpart = header.get("NumPart_ThisFile")
    if not isinstance(numpart, list) or len(numpart) != 6:
        raise SnapshotError(f"{path}: Header/NumPart_ThisFile missing or not a 6-vector")
    return int(numpart[0])


def _read_units(f: h5py.File, path: Path) -> dict[str, float]:
    attrs = _attrs_dict(_require_group(f, "Units", path))
    missing = [k for k in _UNIT_KEYS if k not in attrs]
    if missing:
        raise SnapshotError(f"{path}: Units group lacks attribute(s) {missing}")
    return {k: float(attrs[k]) for k in _UNIT_KEYS}


def _read_config(f: h5py.File, path: Path) -> str:
    config = _require_group(f, "Config", path)
    if "yaml" not in config.attrs:
        raise SnapshotError(f"{path}: Config group lacks the 'yaml' attribute")
    return str(_to_python(config.attrs["yaml"]))


def _read_particles(part: h5py.Group, n: int, path: Path) -> tuple[dict, dict]:
    missing = [k for k in REQUIRED_FIELDS if k not in part]
    if missing:
        raise SnapshotError(f"{path}: PartType0 lacks required dataset(s) {missing}")
    arrays, attrs = {}, {}
    for name, obj in part.items():
        if not isinstance(obj, h5py.Dataset):
            continue
        if obj.ndim == 0 or obj.shape[0] != n:
            raise SnapshotError(
                f"{path}: PartType0/{name} has shape {obj.shape}, "
                f"but NumPart_ThisFile[0] = {n}"
            )
        arrays[name] = obj[()]
        attrs[name] = _attrs_dict(obj)
    for name in ("Coordinates", "Velocities"):
        if arrays[name].ndim != 2 or arrays[name].shape[1] != 3:
            raise SnapshotError(f"{path}: PartType0/{name} must be N x 3, got {arrays[name].shape}")
    return arrays, attrs


def _read_all(path: str | os.PathLike) -> dict[str, Any]:
    """Read a snapshot, including per-dataset attributes under ``field_attrs``."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: no such snapshot")
    try:
        with h5py.File(path, "r") as f:
            header = _attrs_dict(_require_group(f, "Header", path))
            n = _particle_count(header, path)
            fields, field_attrs = _read_particles(_require_group(f, "PartType0", path), n, path)
            return {
                "header": header,
                "units": _read_units(f, path),
                "config_yaml": _read_config(f, path),
                "fields": fields,
                "field_attrs": field_attrs,
            }
    except SnapshotError:
        raise
    except (OSError, KeyError, ValueError, TypeError, RuntimeError) as exc:
        # h5py reports truncation, bad signatures and damaged metadata or
        # data blocks as OSError/KeyError/RuntimeError; present them all as
        # one refusal that names the file.
        raise SnapshotError(f"{path}: unreadable or corrupt snapshot ({exc})") from exc


def read_snapshot(path: str | os.PathLike) -> dict[str, Any]:
    """Read and validate a snapshot written by :func:`write_snapshot`.

    Parameters
    ----------
    path : path-like
        Snapshot file.

    Returns
    -------
    dict
        ``header``: Header attributes as Python scalars, strings and lists;
        ``units``: ``length_cm``, ``mass_g``, ``time_s``;
        ``config_yaml``: the scene text;
        ``fields``: dataset name to :class:`numpy.ndarray`, in code units.

    Raises
    ------
    FileNotFoundError
        ``path`` does not exist.
    SnapshotError
        The file is not HDF5, is truncated or corrupt, lacks the Header,
        Units, Config or PartType0 groups or a required dataset, or has a
        dataset whose length differs from ``NumPart_ThisFile[0]``.
    """
    data = _read_all(path)
    del data["field_attrs"]
    return data


def to_xarray(path: str | os.PathLike):
    """Load a snapshot as an :class:`xarray.Dataset`.

    Scalar fields become variables on dimension ``particle``, vector fields
    on ``("particle", "axis")`` with ``axis = ["x", "y", "z"]``;
    ``ParticleIDs`` is a non-index coordinate along ``particle``.  Dataset
    attributes are kept per variable; the header, the units (prefixed
    ``unit_``) and ``config_yaml`` become global attributes.

    Parameters
    ----------
    path : path-like
        Snapshot file.

    Returns
    -------
    xarray.Dataset
    """
    import xarray as xr  # optional dependency of analysis code only

    data = _read_all(path)
    variables = {}
    for name, arr in data["fields"].items():
        if name == "ParticleIDs":
            continue
        dims = ("particle", "axis") if arr.ndim == 2 else ("particle",)
        variables[name] = xr.Variable(dims, arr, attrs=data["field_attrs"][name])
    coords = {
        "ParticleIDs": (
            "particle",
            data["fields"]["ParticleIDs"],
            data["field_attrs"]["ParticleIDs"],
        ),
        "axis": ["x", "y", "z"],
    }
    attrs = dict(data["header"])
    attrs.update({f"unit_{k}": v for k, v in data["units"].items()})
    attrs["config_yaml"] = data["config_yaml"]
    return xr.Dataset(variables, coords=coords, attrs=attrs)
