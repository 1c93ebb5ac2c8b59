"""Snapshots for other SPH tools: Phantom's native dump (splash, sarracen) and yt.

    lmcb export SNAPSHOT --format phantom --out PATH

:func:`export_phantom` converts one snapshot (``lmcb.engine.snapshots``, SPEC §10) into Phantom's
native binary dump, written by sarracen's ``write_phantom``, so that splash and sarracen open
it.  The dump is double precision (default real = real*8, default int = int*4): positions,
velocities, h, u and rho are the snapshot's float64 values unchanged (h scaled when the
kernel's support is not 2h, below); alpha, divv and per-particle masses are real*4 records,
as in Phantom's own dumps (float32, relative rounding <= 2**-24).

What goes where:

========================  =================================================================
Phantom                   from the snapshot
========================  =================================================================
x, y, z                   Coordinates (zero-padded below 3D, as stored)
vx, vy, vz                Velocities
h                         SmoothingLength * support/2 (see *Smoothing length*)
u                         InternalEnergy (specific, as in Phantom)
iorig                     ParticleIDs (int*8)
rho                       Density, the engine's SPH density (not a standard Phantom array:
                          Phantom recomputes it from h; splash and sarracen use it as the
                          density column)
alpha, divv (real*4)      Alpha, VelocityDivergence, when the snapshot has them
m (real*4)                Masses, only when they are not all equal (see *Masses*)
time                      Header/Time
massoftype                the particle mass (gas, type 1; types 2-8 zero)
hfact                     median of h (rho/m)^(1/dimension): Phantom's rho = m (hfact/h)^d
gamma, ieos = 2           physics.gamma of the snapshot's scene, adiabatic EoS
udist, umass, utime       Units/length_cm, mass_g, time_s
umagfd                    sqrt(4 pi umass/udist)/utime (sphNG's magnetic unit; no field here)
xmin ... zmax             the periodic box of the scene (boundaries.box_lo/box_hi), if periodic
========================  =================================================================

*Smoothing length*: Phantom's default cubic and its Wendland kernels, splash, and sarracen's
default cubic kernel all have a support of 2h.  The engine's kernels have supports of 1h
(Wendland C2), 2h (cubic, Fulk-Quinn), 3h (Gauss) and 4h (Werf), so h is scaled by support/2
(``h_scale`` in the header), which keeps each particle's support radius; for the cubic kernel
h is unchanged.

*Masses*: a Phantom dump holds one mass per particle type.  When the snapshot's masses are all
equal (the usual case) that value is ``massoftype``.  Pair merging can leave unequal masses:
then ``massoftype`` is their mean (the total mass is kept) and the per-particle masses go in an
extra real*4 array ``m``, which splash and sarracen use; Phantom itself ignores it (it has no
per-particle gas masses), and a warning says so.

:func:`yt_load_kwargs` gives the keyword arguments with which ``yt.load`` attaches the
snapshot's code units (yt's Gadget HDF5 frontend does not read the ``Units`` group by itself)
and, for a periodic box whose lower corner is not the origin, its bounding box.

sarracen (and scikit-learn, which it imports) is needed only by :func:`export_phantom`, and is
imported there.
"""
from __future__ import annotations

import math
import os
import warnings
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from lmcb.engine.snapshots import read_snapshot

__all__ = ["ExportError", "add_parser", "export_phantom", "phantom_frame", "yt_load_kwargs"]

EXIT_CONFIG = 2  # as lmcb.cli: refused before anything was written

# Phantom's header and array tags are 16-character records.
_TAG_LEN = 16


class ExportError(ValueError):
    """The snapshot cannot be converted as asked."""


def _scene(config_yaml: str) -> dict:
    from lmcb.engine.scene import load_yaml

    scene = load_yaml(config_yaml) if config_yaml.strip() else {}
    return scene if isinstance(scene, dict) else {}


def _kernel_support(scene: dict) -> tuple[str, float]:
    from lmcb.engine.kernels import KERNELS

    name = (scene.get("physics") or {}).get("kernel", "cubic")  # the schema's default
    if name not in KERNELS:
        raise ExportError(f"the snapshot's scene names kernel {name!r}, not one of {sorted(KERNELS)}")
    return name, float(KERNELS[name].support)


def _gamma(scene: dict) -> float:
    from lmcb.engine.scene import SCHEMA

    gamma = (scene.get("physics") or {}).get("gamma")
    if gamma is None:
        gamma = SCHEMA["properties"]["physics"]["properties"]["gamma"]["default"]
    return float(gamma)


def _periodic_box(scene: dict, dimension: int) -> dict[str, float]:
    bounds = scene.get("boundaries") or {}
    if not bounds.get("periodic"):
        return {}
    lo, hi = bounds.get("box_lo") or [], bounds.get("box_hi") or []
    limits = {}
    for axis, name in enumerate("xyz"[:dimension]):
        if axis < len(lo) and axis < len(hi):
            limits[f"{name}min"] = float(lo[axis])
            limits[f"{name}max"] = float(hi[axis])
    return limits


def phantom_frame(snapshot_path: str | os.PathLike):
    """Build the sarracen frame (particles and header parameters) of a Phantom dump.

    Parameters
    ----------
    snapshot_path : path-like
        A snapshot written by :func:`lmcb.engine.snapshots.write_snapshot`.

    Returns
    -------
    sarracen.SarracenDataFrame
        Columns and ``params`` as in the module's table; ready for ``sarracen.write_phantom``.

    Raises
    ------
    FileNotFoundError, lmcb.engine.snapshots.SnapshotError
        The snapshot is missing or unreadable.
    ExportError
        No particles, non-finite values, or a scene the export cannot interpret.
    """
    import sarracen

    snap = read_snapshot(snapshot_path)
    header, f = snap["header"], snap["fields"]
    n = int(f["ParticleIDs"].shape[0])
    if n == 0:
        raise ExportError(f"{snapshot_path}: the snapshot holds no particles; a Phantom dump needs at least one")
    dimension = int(header.get("Dimension", 3))
    scene = _scene(snap["config_yaml"])
    _, support = _kernel_support(scene)
    h_scale = support / 2.0

    pos, vel = f["Coordinates"], f["Velocities"]
    h = f["SmoothingLength"] * h_scale
    mass, rho = f["Masses"], f["Density"]
    columns: dict[str, np.ndarray] = {
        "x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2], "h": h,
        "vx": vel[:, 0], "vy": vel[:, 1], "vz": vel[:, 2],
        "u": f["InternalEnergy"], "rho": rho,
    }
    real4, massoftype = _real4_arrays(f, snapshot_path)
    _check_representable(snapshot_path, columns, real4, h, rho, mass)
    data = _particle_table(columns, real4, f["ParticleIDs"])

    hfact = float(np.median(h * (rho / mass) ** (1.0 / dimension)))
    params = _dump_params(header, snap["units"], scene, dimension, massoftype=massoftype, hfact=hfact,
                          h_scale=h_scale)
    too_long = [k for k in [*params, *data.columns] if k != "file_identifier" and len(k) > _TAG_LEN]
    if too_long:  # a longer tag would shift every record after it
        raise ExportError(f"Phantom tags are at most {_TAG_LEN} characters: {too_long}")
    return sarracen.SarracenDataFrame(data, params=params)


def _real4_arrays(f: dict[str, np.ndarray], snapshot_path) -> tuple[dict[str, np.ndarray], float]:
    """The dump's real*4 arrays (alpha, divv, and m when the masses differ) and its massoftype."""
    mass = f["Masses"]
    # real*4 arrays, as Phantom writes alpha and divv.  (splash also wants at least one real*4
    # array in the particle block; h stays real*8 so that splash keeps the engine's rho
    # instead of recomputing it from h and hfact.)
    real4: dict[str, np.ndarray] = {}
    if "Alpha" in f:
        real4["alpha"] = f["Alpha"]
    if "VelocityDivergence" in f:
        real4["divv"] = f["VelocityDivergence"]
    if bool(np.all(mass == mass[0])):
        massoftype = float(mass[0])
    else:
        massoftype = float(np.mean(mass))
        # real*4: splash reads a per-particle 'm' only after it has filled the masses from
        # massoftype, i.e. from the real*4 or real*8 records.
        real4["m"] = mass
        warnings.warn(  # stacklevel 3: the caller of phantom_frame
            f"{snapshot_path}: particle masses differ ({mass.min():.6g} to {mass.max():.6g}); "
            "the dump's massoftype is their mean and the masses are in the extra real*4 array 'm', "
            "which splash and sarracen use but Phantom ignores", UserWarning, stacklevel=3)
    return real4, massoftype


def _check_representable(snapshot_path, columns: dict, real4: dict, h, rho, mass) -> None:
    """Refuse (ExportError) values a Phantom dump cannot hold: non-finite, non-positive h, density or
    mass, or real*4 arrays beyond float32's range."""
    for name, arr in {**columns, **real4}.items():
        if not np.all(np.isfinite(arr)):
            raise ExportError(f"{snapshot_path}: {name} has non-finite values; Phantom cannot hold them")
    if not (np.all(h > 0) and np.all(rho > 0) and np.all(mass > 0)):
        raise ExportError(f"{snapshot_path}: h, density and mass must be positive for a Phantom dump")
    big = [name for name, arr in real4.items() if np.any(np.abs(arr) > np.finfo(np.float32).max)]
    if big:
        raise ExportError(f"{snapshot_path}: {big} exceed the range of Phantom's real*4 arrays")


def _particle_table(columns: dict, real4: dict, ids):
    """The particle block as a DataFrame: iorig (int*8), the real*8 columns, then the real*4 arrays."""
    import pandas as pd

    data = pd.DataFrame({name: np.ascontiguousarray(arr, dtype=np.float64) for name, arr in columns.items()})
    for name, arr in real4.items():
        data[name] = np.ascontiguousarray(arr, dtype=np.float32)
    # Phantom's particle id array, an int*8 like ParticleIDs.
    data.insert(0, "iorig", np.ascontiguousarray(ids, dtype=np.int64))
    return data


def _dump_params(header: dict, units: dict, scene: dict, dimension: int, *, massoftype: float, hfact: float,
                 h_scale: float) -> dict[str, Any]:
    """The dump's header parameters: identification, time, masses, EoS, kernel scale, units, periodic box."""
    length, m_unit, t_unit = units["length_cm"], units["mass_g"], units["time_s"]
    case_id = str(header.get("CaseId", ""))
    code_version = str(header.get("CodeVersion", ""))
    params: dict[str, Any] = {
        # 'F' full dump, 'T' tagged format; "Phantom" marks it as Phantom's, not sphNG's.
        # Fixed text (no date) so that one snapshot always gives the same bytes.
        "file_identifier": f"FT:Phantom:lmcb {code_version} export of {case_id}"[:100],
        "nblocks": np.int32(1),
        "time": np.float64(header["Time"]),
        "massoftype": np.float64(massoftype),
        "hfact": np.float64(hfact),
        "gamma": np.float64(_gamma(scene)),
        "ieos": np.int32(2),
        "h_scale": np.float64(h_scale),
        "udist": np.float64(length),
        "umass": np.float64(m_unit),
        "utime": np.float64(t_unit),
        "umagfd": np.float64(math.sqrt(4.0 * math.pi * m_unit / length) / t_unit),
    }
    params.update({k: np.float64(v) for k, v in _periodic_box(scene, dimension).items()})
    return params


def export_phantom(snapshot_path: str | os.PathLike, out_path: str | os.PathLike) -> Path:
    """Write a snapshot as a Phantom native dump (double precision), through sarracen.

    Parameters
    ----------
    snapshot_path : path-like
        The snapshot (SPEC §10).
    out_path : path-like
        The dump to write (conventionally ``name_NNNNN``); its directory is created.  Written
        to a temporary file in the same directory and renamed, so a reader never sees half a dump.

    Returns
    -------
    pathlib.Path
        ``out_path``.

    Raises
    ------
    FileNotFoundError, lmcb.engine.snapshots.SnapshotError, ExportError
        See :func:`phantom_frame`.
    ImportError
        sarracen (or scikit-learn, which it imports) is not installed.
    """
    try:
        import sarracen
    except ImportError as exc:
        raise ImportError(f"the Phantom export needs sarracen and scikit-learn ({exc}); "
                          "pip install sarracen scikit-learn") from exc
    sdf = phantom_frame(snapshot_path)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f"{out.name}.tmp-{os.getpid()}")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)  # units are set; nothing to warn about
            sarracen.write_phantom(str(tmp), sdf)
        os.replace(tmp, out)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return out


def yt_load_kwargs(snapshot_path: str | os.PathLike) -> dict[str, Any]:
    """Keyword arguments for ``yt.load(snapshot_path, **kwargs)`` that carry the snapshot's units.

    yt's Gadget HDF5 frontend opens a snapshot without them, but then assumes GADGET's default
    units (kpc, 1e10 Msun, km/s) for the stored code-unit values; it reads the ``Units`` group
    only when given as ``unit_base``.  For a periodic box the bounding box is the scene's
    (yt would otherwise assume [0, BoxSize) on each axis, which the engine's boxes, e.g.
    [-0.5, 0.5)^3, do not fill); unused axes below 3D get [-BoxSize/2, BoxSize/2] around the
    zero padding.  yt turns periodicity off when given a bounding box (it says so in a warning):
    its SPH operations then do not wrap across the box faces.

    Returns
    -------
    dict
        ``unit_base`` (UnitLength_in_cm, UnitMass_in_g, UnitVelocity_in_cm_per_s,
        UnitTime_in_s, UnitEnergy_in_cgs) and, for a periodic box, ``bounding_box``.
    """
    snap_units = read_snapshot(snapshot_path)["units"]
    length, mass, t = snap_units["length_cm"], snap_units["mass_g"], snap_units["time_s"]
    unit_base = {
        "UnitLength_in_cm": length,
        "UnitMass_in_g": mass,
        "UnitVelocity_in_cm_per_s": length / t,
        "UnitTime_in_s": t,
        "UnitEnergy_in_cgs": mass * length**2 / t**2,
    }
    kwargs: dict[str, Any] = {"unit_base": unit_base}
    with h5py.File(snapshot_path, "r") as f:
        dimension = int(f["Header"].attrs.get("Dimension", 3))
        box_size = float(f["Header"].attrs.get("BoxSize", 0.0))
        config_yaml = f["Config"].attrs["yaml"]
    if isinstance(config_yaml, bytes):
        config_yaml = config_yaml.decode()
    limits = _periodic_box(_scene(str(config_yaml)), dimension)
    if box_size > 0 and limits:
        box = [[-0.5 * box_size, 0.5 * box_size] for _ in range(3)]
        for axis, name in enumerate("xyz"[:dimension]):
            if f"{name}min" in limits:
                box[axis] = [limits[f"{name}min"], limits[f"{name}max"]]
        kwargs["bounding_box"] = box
    return kwargs


# --------------------------------------------------------------------------------------------
# command line
# --------------------------------------------------------------------------------------------

FORMATS = ("phantom",)


def _cmd_export(args) -> int:
    import sys

    from lmcb.engine.rundir import RunDirError, refuse_own_input
    from lmcb.engine.snapshots import SnapshotError

    snapshot = Path(args.snapshot)
    inputs = [snapshot] + ([snapshot.parent.parent] if snapshot.parent.name == "snapshots" else [])
    try:
        refuse_own_input("lmcb export", args.out, inputs)
        out = export_phantom(args.snapshot, args.out)
    except (FileNotFoundError, SnapshotError, ExportError, ImportError, RunDirError) as exc:
        print(f"lmcb export: {exc}", file=sys.stderr)
        return EXIT_CONFIG
    print(f"{args.snapshot} -> {out} (Phantom dump, double precision)")
    return 0


def add_parser(subparsers) -> Any:
    """Add ``export SNAPSHOT --format phantom --out PATH`` to an argparse subparsers object.

    The command's function is set as ``func`` (it returns the exit status: 0, or 2 when the
    snapshot is missing, unreadable or cannot be converted).
    """
    cmd = subparsers.add_parser("export", help="convert a snapshot for other SPH tools (Phantom dump for splash/sarracen)")
    cmd.add_argument("snapshot", help="snapshot file (DIR/snapshots/snap_NNNNN.h5)")
    cmd.add_argument("--format", choices=FORMATS, default="phantom",
                     help="output format: phantom (Phantom's native dump, read by splash and sarracen)")
    cmd.add_argument("--out", required=True, help="output file")
    cmd.set_defaults(func=_cmd_export)
    return cmd
