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

The datasets' metadata (:data:`FIELD_SPECS`, :class:`FieldSpec`) and the checks of a writer's
arrays live in :mod:`lmcb.engine.snapshot_fields`; their names are importable from here too.
"""

from __future__ import annotations

import math
import operator
import os
import re
import uuid
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from lmcb.engine.atomic import write_hdf5_atomic
from lmcb.engine.snapshot_fields import (FIELD_SPECS, REQUIRED_FIELDS, FieldSpec, _prepare_fields,
                                         cgs_factor)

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


_UNIT_KEYS = ("length_cm", "mass_g", "time_s")
_SWIFT_FACTOR_ATTR = "Conversion factor to CGS (not including cosmological corrections)"
# Seconds in a Julian gigayear (pynbody's and the IAU's year of 365.25 days).
_GYR_S = 3.15576e16
_SNAP_RE = re.compile(r"^snap_(\d{5,})\.h5$")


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


def _check_header_values(
    *, time: Any, step: Any, dimension: Any, box_size: Any, texts: Mapping[str, Any]
) -> tuple[float, int, int, float]:
    """The scalar and text arguments of :func:`write_snapshot`, checked: ``(time, step, dimension, box_size)``
    as the header stores them, or ValueError/TypeError naming the first bad one."""
    dimension = operator.index(dimension)
    if dimension not in (1, 2, 3):
        raise ValueError(f"dimension must be 1, 2 or 3, got {dimension}")
    step = operator.index(step)
    time, box_size = float(time), float(box_size)
    if not math.isfinite(time):
        raise ValueError(f"time must be finite, got {time}")
    if not (math.isfinite(box_size) and box_size >= 0.0):
        raise ValueError(f"box_size must be finite and >= 0, got {box_size}")
    for label, text in texts.items():
        if not isinstance(text, str):
            raise TypeError(f"{label} must be str, got {type(text).__name__}")
    return time, step, dimension, box_size


def _temporary_path(path: Path) -> Path:
    """``<path>.tmp-<pid>-<token>`` beside ``path``: the pid for humans inspecting leftovers, a random
    token so that two threads of one process writing the same snapshot cannot share a temp file."""
    return path.with_name(f"{path.name}.tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}")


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
    time, step, dimension, box_size = _check_header_values(
        time=time, step=step, dimension=dimension, box_size=box_size,
        texts={"case_id": case_id, "code_version": code_version, "config_yaml": config_yaml},
    )
    units = _check_units(units)
    arrays, specs, n = _prepare_fields(fields, dimension, field_specs or {})
    header = _header_attrs(
        n, time=time, step=step, dimension=dimension, box_size=box_size,
        case_id=case_id, code_version=code_version, time_s=units["time_s"],
    )

    path.parent.mkdir(parents=True, exist_ok=True)
    # The file is built in memory and written with plain I/O: a full disk
    # raises one OSError naming the snapshot (lmcb.engine.atomic).
    write_hdf5_atomic(path, lambda f: _fill_file(f, header, units, config_yaml, arrays, specs),
                      tmp=_temporary_path(path))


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
