"""Reduce one run's snapshots to its profile dataset (SPEC §8), and combine datasets across cases.

``reduce_run(run_dir)`` reads every *finished* snapshot of a run (``lmcb.engine.snapshots`` writes
them atomically; a file that does not open as a complete snapshot — a job killed while copying,
a truncated disk — is skipped with a warning and listed in the ``skipped_snapshots``
attribute, never used) and returns an ``xarray.Dataset`` with

- ``time``: disc diagnostics per snapshot (SPEC §8 [decision] definitions, ``lmcb.analysis.disc``):
  ``n_total``, ``disc_n``, ``disc_mass``, ``disc_radius`` (95th percentile of r_xy),
  ``disc_thickness`` (90th percentile of |z|/r_xy), ``torus_peak`` (r_xy of the maximum of the
  binned mean density inside ``TORUS_R_MAX``, short of the stream's entry), ``kepler_deviation`` (median |v/v_K − 1| for r_xy < 0.15),
  ``s_fit`` (least-squares S of ε = S r_xy^−3/2, disc particles with |z| < 0.1 r_xy),
  ``nn_median`` (median neighbour count of disc particles);
- ``(time, r_bin)`` and ``(time, z_bin)``: radial and vertical distributions of ρ, ε and the
  inertial speed v of disc particles (mean and the 10/50/90 percentiles per bin, and counts);
- ``(time, h_bin)``, ``(time, nn_bin)``: histograms of h and of the neighbour count;
- ``particle``: the scatter of the last snapshot (positions, inertial velocities, ρ, ε, h,
  N_n, mass, disc flag) that the xy and (r_xy, z) maps draw;
- ``(view, v_los)``: optically thin emission-line profiles of the last snapshot (SPEC §8);
  ``view`` is a numeric code (``flag_values`` 0-3, ``flag_meanings``) with the labels of
  ``VIEWS`` (``-z``, ``+x``, ``+y``, ``x+y``) as the auxiliary coordinate ``view_name``:
  ``emission_line(ds, "x+y")`` selects one;
- ``rate_time``: the cumulative counts of ``rates.csv`` and the rates (their differences);
- ``energy_time``: the energy budget of ``energy.csv`` (``lmcb.engine.run.ENERGY_COLUMNS``): the
  domain's kinetic, thermal and potential energy, what left and entered it, the signed budget error
  and the cumulative rejected steps and particle-steps (a run resumed from a checkpoint older than
  ``energy.csv`` has them from the resume on).

The files follow CF-1.8 (``tests/test_cf.py`` runs ``cfchecks`` on one): every variable has a
``long_name`` and a ``units`` valid for UDUNITS-2; the values are dimensionless code units, and
each ``units`` is the cgs value of its code unit (e.g. ``"3.98 g cm-3"``), so a reader converts
without guessing. Time is the exception CF's time rules ask for: ``time`` and ``rate_time`` are in
units of t0 (``units: "1"``, the value of t0 in ``t0_s``, an attribute of the dataset and of each),
and the auxiliary coordinates ``time_s`` and ``rate_time_s`` give them in seconds. No CF standard
name describes these astrophysical quantities (the table's densities, speeds and energies are of
air, sea water, ...), so none is set rather than a wrong one.
"""
from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from lmcb.analysis.disc import disc_mask
from lmcb.caseid import AXES
from lmcb.engine import rundir
from lmcb.engine.binary import Binary
from lmcb.engine.snapshots import SnapshotError, list_snapshots, read_snapshot

log = logging.getLogger("lmcb.reduce")

R_EDGES = np.linspace(0.0, 0.6, 61)
Z_EDGES = np.linspace(-0.15, 0.15, 61)
H_EDGES = np.geomspace(1e-4, 0.2, 41)
NN_EDGES = np.geomspace(1.0, 1e4, 41)
V_LOS_EDGES = np.linspace(-4.0, 4.0, 161)
VIEWS = {"-z": (0.0, 0.0, -1.0), "+x": (1.0, 0.0, 0.0), "+y": (0.0, 1.0, 0.0),
         "x+y": (1.0 / math.sqrt(2.0), 1.0 / math.sqrt(2.0), 0.0)}
KEPLER_R_MAX = 0.15          # C9: the inner disc where v should be Keplerian
#: C4's torus is looked for inside this r_xy: beyond it the stream enters the lobe (L1 at 0.5) as
#: dense as ρ_inj, which outweighs a damped or young disc's own peak (the quick damped Werf disc's
#: densest bin was the stream's, r = 0.485, at every time).
TORUS_R_MAX = 0.4
MIDPLANE_Z_OVER_R = 0.1      # C8: the disc particles near z = 0 that the S fit uses
PERCENTILES = (10, 50, 90)
CASE_AXES = AXES  # the grid's axes, the combined dataset's index


#: The time series of a run's snapshots before it was parked (``reduce_partial``), kept in the run
#: directory beside the checkpoint it resumes from.
PARTIAL = rundir.PARTIAL


class ReductionError(RuntimeError):
    """A run directory that cannot be reduced (no record, no usable snapshot)."""


def open_profiles(path) -> xr.Dataset:
    """``xr.open_dataset`` of a profile dataset, a ``ReductionError`` naming the file when it is
    missing or not a dataset (xarray says only that no backend matched)."""
    try:
        return xr.open_dataset(path)
    except (OSError, ValueError) as exc:
        what = "does not exist" if not Path(path).exists() else f"is not a readable netCDF dataset ({exc.__class__.__name__})"
        raise ReductionError(f"{path} {what}") from None


def binary_of_config(config: dict) -> Binary:
    """The binary of a resolved scene, in code units (M0 = M1 + M2 = 1, r0 = d12)."""
    b = config["binary"]
    total = b["m1_msun"] + b["m2_msun"]
    return Binary(m1=b["m1_msun"] / total, m2=b["m2_msun"] / total, separation=1.0)


def _units(record: dict) -> dict:
    u = record["units"]
    length, mass, time = u["length_cm"], u["mass_g"], u["time_s"]
    v = length / time
    return {"r0": f"{length:.6g} cm", "t0": "1", "t0_s": time, "rho0": f"{mass / length**3:.6g} g cm-3",
            "v0": f"{v:.6g} cm s-1", "eps0": f"{v * v:.6g} erg g-1", "m0": f"{mass:.6g} g",
            "rate0": f"{1.0 / time:.6g} s-1", "e0": f"{mass * v * v:.6g} erg", "1": "1"}


def _binned_stats(x, values: dict, edges) -> dict:
    """Mean, percentiles and count of each value array in the bins of x."""
    nb = len(edges) - 1
    idx = np.digitize(x, edges) - 1
    ok = (idx >= 0) & (idx < nb)
    idx = idx[ok]
    out = {"count": np.bincount(idx, minlength=nb).astype(float)}
    order = np.argsort(idx, kind="stable")
    starts = np.searchsorted(idx[order], np.arange(nb + 1))
    for name, v in values.items():
        v = v[ok][order]
        mean = np.full(nb, np.nan)
        pct = np.full((len(PERCENTILES), nb), np.nan)
        for b in range(nb):
            seg = v[starts[b]:starts[b + 1]]
            if seg.size:
                mean[b] = seg.mean()
                pct[:, b] = np.percentile(seg, PERCENTILES)
        out[f"{name}_mean"] = mean
        for k, p in enumerate(PERCENTILES):
            out[f"{name}_p{p}"] = pct[k]
    return out


def _peak_radius(rho_mean, count, r_centres):
    """r_xy of the densest radial bin (mean rho, bins of at least 3 particles) inside TORUS_R_MAX."""
    ok = (count >= 3) & (r_centres < TORUS_R_MAX) & np.isfinite(rho_mean)
    return r_centres[np.flatnonzero(ok)[np.argmax(rho_mean[ok])]] if ok.any() else math.nan


def torus_peak(ds: xr.Dataset) -> np.ndarray:
    """The torus peak at each time from the dataset's radial profile (``radial_rho_mean``,
    ``radial_count``): ``torus_peak`` as this version reduces it, also for a dataset reduced before
    the peak was held inside TORUS_R_MAX (claim C4 and the damped EoS's calibration read this)."""
    r = ds["r_bin"].values
    return np.array([_peak_radius(m, c, r) for m, c in zip(ds["radial_rho_mean"].values, ds["radial_count"].values)])


def inertial_velocity(pos, vel, omega):
    """Velocity relative to the primary in the inertial frame: v_rot + Omega z-hat x r."""
    v = vel.copy()
    v[:, 0] -= omega * pos[:, 1]
    v[:, 1] += omega * pos[:, 0]
    return v


def disc_diagnostics(pos, vel, rho, eint, nnb, mass, binary: Binary) -> dict:
    """The per-snapshot scalars of SPEC §8 and §11 (NaN where the disc is empty)."""
    mask = disc_mask(pos, binary) if len(pos) else np.zeros(0, bool)
    nan = float("nan")
    out = {"n_total": float(len(pos)), "disc_n": float(mask.sum()), "disc_mass": float(mass[mask].sum()),
           "disc_radius": nan, "disc_thickness": nan, "torus_peak": nan, "kepler_deviation": nan,
           "s_fit": nan, "nn_median": nan}
    if mask.sum() < 2:
        return out
    p, v = pos[mask], inertial_velocity(pos[mask], vel[mask], binary.omega)
    r_xy = np.hypot(p[:, 0], p[:, 1])
    out["disc_radius"] = float(np.percentile(r_xy, 95))
    out["disc_thickness"] = float(np.percentile(np.abs(p[:, 2]) / np.maximum(r_xy, 1e-12), 90))
    stats = _binned_stats(r_xy, {"rho": rho[mask]}, R_EDGES)
    out["torus_peak"] = float(_peak_radius(stats["rho_mean"], stats["count"], _bin_centres(R_EDGES)))
    inner = r_xy < KEPLER_R_MAX
    if inner.any():
        v_k = np.sqrt(binary.m1 / np.maximum(r_xy[inner], 1e-12))
        out["kepler_deviation"] = float(np.median(np.abs(np.linalg.norm(v[inner], axis=1) / v_k - 1.0)))
    mid = np.abs(p[:, 2]) < MIDPLANE_Z_OVER_R * r_xy
    if mid.sum() >= 2:
        basis = r_xy[mid] ** -1.5
        out["s_fit"] = float(np.dot(basis, eint[mask][mid]) / np.dot(basis, basis))  # least squares eps = S r^-3/2
    out["nn_median"] = float(np.median(nnb[mask]))
    return out


def emission_lines(pos, vel, rho, eint, mass, gamma, mu, omega) -> np.ndarray:
    """SPEC §8: optically thin line profiles (m ρ weight, thermal Gaussian width) in 4 views,
    each normalised to the peak of the −z view; shape (view, v_los bin)."""
    centres = 0.5 * (V_LOS_EDGES[1:] + V_LOS_EDGES[:-1])
    v = inertial_velocity(pos, vel, omega)
    sigma = np.sqrt(np.maximum((gamma - 1.0) * eint / mu, 0.0))
    sigma = np.maximum(sigma, 0.5 * (V_LOS_EDGES[1] - V_LOS_EDGES[0]))  # unresolved widths fill one bin
    weight = mass * rho
    lines = np.zeros((len(VIEWS), centres.size))
    for k, direction in enumerate(VIEWS.values()):
        v_los = v @ np.asarray(direction)
        for start in range(0, len(v_los), 4096):  # chunks keep the (particles x bins) block small
            s = slice(start, start + 4096)
            g = np.exp(-0.5 * ((centres[None, :] - v_los[s, None]) / sigma[s, None]) ** 2)
            lines[k] += (weight[s, None] / (math.sqrt(2 * math.pi) * sigma[s, None]) * g).sum(axis=0)
    peak = lines[0].max()
    return lines / peak if peak > 0 else lines


def read_rates(run_dir: Path) -> pd.DataFrame | None:
    path = run_dir / "rates.csv"
    if not path.is_file():
        return None
    df = pd.read_csv(path)
    dt = df["time"].diff()
    for col in ("injected", "accreted", "lost"):
        df[f"{col}_rate"] = df[col].diff() / dt
    return df


def read_energy(run_dir: Path) -> pd.DataFrame | None:
    path = run_dir / "energy.csv"
    return pd.read_csv(path) if path.is_file() else None


def usable_snapshots(run_dir: Path) -> tuple[list[dict], list[str]]:
    """The snapshots that read back complete, and the names of those skipped."""
    good, skipped = [], []
    for path in list_snapshots(run_dir):
        try:
            good.append(read_snapshot(path))
        except (SnapshotError, OSError) as exc:
            log.warning("%s: skipped (%s)", path, exc)
            skipped.append(path.name)
    return good, skipped


def reduce_run(run_dir, profile: str | None = None, axes: dict | None = None) -> xr.Dataset:
    """The profile dataset of one run directory (see the module docstring)."""
    run_dir = Path(run_dir)
    record = _binary_record(run_dir)
    snaps, skipped = usable_snapshots(run_dir)
    if not snaps:
        raise ReductionError(f"{run_dir}: no complete snapshot to reduce"
                             + (f" (skipped: {', '.join(skipped)})" if skipped else ""))
    config = record["config"]
    binary = binary_of_config(config)
    units = _units(record)

    ds = with_earlier_profiles(_time_series(*_snapshot_profiles(snaps, binary), units), run_dir)
    times = ds["time"].values
    last = snaps[-1]["fields"]
    ds = _last_snapshot(ds, last, binary, units, config["physics"]["gamma"], config["physics"]["mu"])
    ds.attrs["scatter_time"] = float(snaps[-1]["header"]["Time"])
    ds = _rate_series(ds, read_rates(run_dir), last, record, units)
    ds = _energy_series(ds, read_energy(run_dir), units)

    ds.attrs.update(case_id=record["case_id"], status=record["status"], error=record["error"] or "",
                    code_version=record["code_version"], t_end=float(record["t_end"]),
                    t_reached=float(record.get("t_reached") or times[-1]), profile=profile or "",
                    skipped_snapshots=",".join(skipped), wall_s=float(record["wall_s"]),
                    particle_steps=int(record["particle_steps"]), steps=int(record["steps"]),
                    Conventions="CF-1.8", title=f"Profile dataset of {record['case_id']}",
                    source="lmcb.analysis.reduce from the run's snapshots, rates.csv, energy.csv and record.json")
    if axes is not None:
        ds = ds.assign_coords({k: ((), v, AXIS_ATTRS.get(k, {})) for k, v in axes.items()})
    return ds


def reduce_partial(run_dir) -> xr.Dataset:
    """The time series (``time`` and its profiles) of an unfinished run's snapshots so far, with
    those of an earlier ``PARTIAL`` of the run: what ``lmcb record park`` carries to another machine
    in place of the snapshots."""
    import yaml

    run_dir = Path(run_dir)
    scene_path = run_dir / "scene.yaml"
    if not scene_path.is_file():
        raise ReductionError(f"{run_dir}: no scene.yaml (not a run directory)")
    config = yaml.safe_load(scene_path.read_text())
    if not isinstance(config, dict) or "binary" not in config:
        raise ReductionError(f"{run_dir}: the profile reduction is for binary scenes (no `binary` in scene.yaml)")
    snaps, skipped = usable_snapshots(run_dir)
    if not snaps:
        partial = run_dir / PARTIAL
        if partial.is_file():
            return open_profiles(partial).load()
        raise ReductionError(f"{run_dir}: no complete snapshot to reduce"
                             + (f" (skipped: {', '.join(skipped)})" if skipped else ""))
    ds = _time_series(*_snapshot_profiles(snaps, binary_of_config(config)), _units({"units": snaps[0]["units"]}))
    return with_earlier_profiles(ds, run_dir)


def with_earlier_profiles(ds: xr.Dataset, run_dir: Path) -> xr.Dataset:
    """``ds`` (a time series of the snapshots in ``run_dir``) preceded by the times of the run's
    ``PARTIAL`` that come before its first snapshot: a run resumed from a parked checkpoint has
    only the snapshots written since (``lmcb.study.record.unpark``)."""
    path = Path(run_dir) / PARTIAL
    if not path.is_file():
        return ds
    with open_profiles(path) as partial:
        earlier = partial.sel(time=partial["time"] < float(ds["time"].values[0])).load()
    if earlier.sizes["time"] == 0:
        return ds
    timed = [name for name in ds.data_vars if "time" in ds[name].dims]
    return xr.concat([earlier[timed], ds[timed]], dim="time", data_vars="all", coords="minimal",
                     combine_attrs="override").assign_attrs(ds.attrs)


def _binary_record(run_dir: Path) -> dict:
    """The run's ``record.json``, refused when it is missing, not JSON, or not of a binary scene."""
    record_path = run_dir / "record.json"
    if not record_path.is_file():
        raise ReductionError(f"{run_dir}: no record.json — the run has not finished (run it first)")
    try:
        record = json.loads(record_path.read_text())
    except json.JSONDecodeError as exc:
        raise ReductionError(f"{record_path}: not valid JSON ({exc})") from None
    if "binary" not in record["config"]:
        raise ReductionError(f"{run_dir}: the profile reduction is for binary scenes (no `binary` in the config)")
    return record


def _snapshot_profiles(snaps: list, binary: Binary) -> tuple[list, list, list, list, list, list]:
    """Per snapshot: its time, disc diagnostics, radial and vertical binned stats of the disc
    particles' ρ, ε and inertial speed, and the histograms of h and of the neighbour count."""
    times, diags, radial, vertical, hh, nh = [], [], [], [], [], []
    for snap in snaps:
        f = snap["fields"]
        pos, vel = f["Coordinates"], f["Velocities"]
        rho, eint, h, nnb, mass = f["Density"], f["InternalEnergy"], f["SmoothingLength"], f["NeighbourCount"], f["Masses"]
        times.append(float(snap["header"]["Time"]))
        diags.append(disc_diagnostics(pos, vel, rho, eint, nnb, mass, binary))
        mask = disc_mask(pos, binary) if len(pos) else np.zeros(0, bool)
        speed = np.linalg.norm(inertial_velocity(pos[mask], vel[mask], binary.omega), axis=1)
        values = {"rho": rho[mask], "eps": eint[mask], "v": speed}
        radial.append(_binned_stats(np.hypot(pos[mask, 0], pos[mask, 1]), values, R_EDGES))
        vertical.append(_binned_stats(pos[mask, 2], values, Z_EDGES))
        hh.append(np.histogram(h, H_EDGES)[0])
        nh.append(np.histogram(np.maximum(nnb, 1), NN_EDGES)[0])
    return times, diags, radial, vertical, hh, nh


def _bin_centres(edges):
    return 0.5 * (edges[1:] + edges[:-1])


def _time_attrs(t0_s: float) -> dict:
    """CF attributes of a time axis in units of t0 (its value in seconds alongside)."""
    return {"units": "1", "long_name": "simulation time in units of t0", "t0_s": t0_s}


def _time_series(times, diags, radial, vertical, hh, nh, units: dict) -> xr.Dataset:
    """The dataset's ``time``, ``(time, r_bin)``, ``(time, z_bin)``, ``(time, h_bin)`` and ``(time, nn_bin)``
    variables from :func:`_snapshot_profiles`, with their coordinates."""
    t0_s = units["t0_s"]
    ds = xr.Dataset(coords={"time": ("time", np.array(times), _time_attrs(t0_s)),
                            "time_s": ("time", np.array(times) * t0_s, {"units": "s", "long_name": "simulation time"}),
                            "r_bin": ("r_bin", _bin_centres(R_EDGES), {"units": units["r0"], "long_name": "r_xy bin centre"}),
                            "z_bin": ("z_bin", _bin_centres(Z_EDGES), {"units": units["r0"], "long_name": "z bin centre"}),
                            "h_bin": ("h_bin", np.sqrt(H_EDGES[1:] * H_EDGES[:-1]),
                                      {"units": units["r0"], "long_name": "h bin centre (geometric)"}),
                            "nn_bin": ("nn_bin", np.sqrt(NN_EDGES[1:] * NN_EDGES[:-1]),
                                       {"units": "1", "long_name": "neighbour-count bin centre (geometric)"})})
    ds.attrs["t0_s"] = t0_s
    diag_units = {"n_total": "1", "disc_n": "1", "disc_mass": units["m0"], "disc_radius": units["r0"],
                  "disc_thickness": "1", "torus_peak": units["r0"], "kepler_deviation": "1",
                  "s_fit": units["eps0"], "nn_median": "1"}
    for name, unit in diag_units.items():
        ds[name] = ("time", np.array([d[name] for d in diags]), {"units": unit, "long_name": DIAG_LONG_NAMES[name]})
    qty_units = {"rho": units["rho0"], "eps": units["eps0"], "v": units["v0"]}
    for dim, rows in (("r_bin", radial), ("z_bin", vertical)):
        prefix = "radial" if dim == "r_bin" else "vertical"
        for key in rows[0]:
            unit = "1" if key == "count" else qty_units[key.split("_")[0]]
            ds[f"{prefix}_{key}"] = (("time", dim), np.array([r[key] for r in rows]),
                                     {"units": unit, "long_name": _binned_long_name(prefix, key)})
    ds["h_hist"] = (("time", "h_bin"), np.array(hh), {"units": "1", "long_name": "particles per h bin"})
    ds["nn_hist"] = (("time", "nn_bin"), np.array(nh), {"units": "1", "long_name": "particles per N_n bin"})
    return ds


def _last_snapshot(ds: xr.Dataset, last: dict, binary: Binary, units: dict, gamma: float, mu: float) -> xr.Dataset:
    """``ds`` with the ``particle`` scatter and the ``(view, v_los)`` emission lines of the last snapshot."""
    pos, vel = last["Coordinates"], last["Velocities"]
    vin = inertial_velocity(pos, vel, binary.omega)
    scatter = {"x": pos[:, 0], "y": pos[:, 1], "z": pos[:, 2], "vx": vin[:, 0], "vy": vin[:, 1], "vz": vin[:, 2],
               "rho": last["Density"], "eps": last["InternalEnergy"], "h": last["SmoothingLength"],
               "nn": last["NeighbourCount"], "mass": last["Masses"]}
    scatter_units = {"x": "r0", "y": "r0", "z": "r0", "vx": "v0", "vy": "v0", "vz": "v0", "rho": "rho0",
                     "eps": "eps0", "h": "r0", "nn": "1", "mass": "m0"}
    for name, arr in scatter.items():
        ds[f"particle_{name}"] = ("particle", np.asarray(arr), {"units": units[scatter_units[name]],
                                                                "long_name": f"{SCATTER_LONG_NAMES[name]} of each particle "
                                                                             "at the last snapshot"})
    ds["particle_in_disc"] = ("particle", disc_mask(pos, binary).astype(np.int8) if len(pos) else np.zeros(0, np.int8),
                              {"long_name": "inside the primary's Roche lobe (SPEC §8)",
                               "flag_values": np.array([0, 1], np.int8), "flag_meanings": "outside_disc in_disc"})

    ds = ds.assign_coords(view=("view", np.arange(len(VIEWS), dtype=np.int8),
                                {"long_name": "direction of the line of sight", "units": "1", "flag_values": np.arange(len(VIEWS), dtype=np.int8),
                                 "flag_meanings": " ".join(VIEW_MEANINGS[v] for v in VIEWS)}),
                          view_name=("view", list(VIEWS), {"long_name": "line of sight (label of view)"}),
                          v_los=("v_los", _bin_centres(V_LOS_EDGES), {"units": units["v0"],
                                                                      "long_name": "line-of-sight velocity (bin centre)"}))
    ds["emission_line"] = (("view", "v_los"), emission_lines(pos, vel, last["Density"], last["InternalEnergy"],
                                                             last["Masses"], gamma, mu, binary.omega),
                           {"units": "1", "long_name": "line profile normalised to the peak of the -z view"})
    return ds


def _rate_series(ds: xr.Dataset, rates, last: dict, record: dict, units: dict) -> xr.Dataset:
    """``ds`` with the ``rate_time`` counts and rates of ``rates.csv`` and the particle mass that converts
    a rate to g/s; unchanged when the run wrote no rates."""
    if rates is None or not len(rates):
        return ds
    rate_t = rates["time"].to_numpy()
    t0_s = units["t0_s"]
    ds = ds.assign_coords(rate_time=("rate_time", rate_t, {**_time_attrs(t0_s), "long_name": "time of the rate sample in units of t0"}),
                          rate_time_s=("rate_time", rate_t * t0_s, {"units": "s", "long_name": "time of the rate sample"}))
    for col in ("n_domain", "injected", "accreted", "lost"):
        ds[col] = ("rate_time", rates[col].to_numpy(dtype=float), {"units": "1", "long_name": f"cumulative {col}"})
    for col in ("injected_rate", "accreted_rate", "lost_rate"):
        ds[col] = ("rate_time", rates[col].to_numpy(dtype=float),
                   {"units": units["rate0"], "long_name": f"{col.split('_')[0]} particles per unit time"})
    particle_mass = float(last["Masses"][0]) if len(last["Masses"]) else float("nan")
    ds.attrs["particle_mass"] = particle_mass
    ds.attrs["g_per_s_per_rate"] = particle_mass * record["units"]["mass_g"] / record["units"]["time_s"]
    return ds


#: long_name of each disc diagnostic (SPEC §8 and §11).
DIAG_LONG_NAMES = {
    "n_total": "number of particles", "disc_n": "number of disc particles", "disc_mass": "mass of the disc",
    "disc_radius": "disc radius (95th percentile of r_xy of disc particles)",
    "disc_thickness": "disc angular thickness (90th percentile of |z|/r_xy)",
    "torus_peak": "r_xy of the maximum of the binned mean density (r_xy < 0.4)", "kepler_deviation":
        "median |v/v_K - 1| of disc particles with r_xy < 0.15",
    "s_fit": "least-squares S of eps = S r_xy^-3/2 (disc particles near the midplane)",
    "nn_median": "median neighbour count of disc particles"}
SCATTER_LONG_NAMES = {"x": "x position", "y": "y position", "z": "z position", "vx": "inertial x velocity",
                      "vy": "inertial y velocity", "vz": "inertial z velocity", "rho": "density",
                      "eps": "specific thermal energy", "h": "smoothing length", "nn": "neighbour count", "mass": "mass"}
_QUANTITY_NAMES = {"rho": "density", "eps": "specific thermal energy", "v": "inertial speed"}
#: flag_meanings words of the emission-line views (CF: one word each).
VIEW_MEANINGS = {"-z": "minus_z_face_on", "+x": "plus_x_edge_on", "+y": "plus_y_edge_on", "x+y": "x_plus_y_edge_on"}
#: Attributes of the case-axis scalar coordinates (``case_axes_coords``).
AXIS_ATTRS = {"kernel": {"long_name": "smoothing kernel"}, "adaptive": {"long_name": "smoothing-length mode"},
              "dissipation": {"long_name": "dissipation scheme"},
              "refine": {"long_name": "kernel refinements on (1) or off (0)", "units": "1"},
              "xsph": {"long_name": "XSPH on (1) or off (0)", "units": "1"},
              "gamma": {"long_name": "adiabatic index", "units": "1"},
              "viscosity": {"long_name": "turbulent viscosity parameter M (0: inviscid)", "units": "1"},
              "case_id": {"long_name": "case id (SPEC §10)"}}


ENERGY_NAMES = {"kinetic": "kinetic energy of the domain's particles",
                "thermal": "thermal energy of the domain's particles",
                "potential": "Roche potential energy of the domain's particles (binary frame)",
                "accreted": "energy carried out by accreted particles", "lost": "energy carried out by lost particles",
                "initial": "energy of the initial particles", "injected": "energy brought in by injected particles"}


def _energy_series(ds: xr.Dataset, energy, units: dict) -> xr.Dataset:
    """``ds`` with energy.csv's budget on its own axis ``energy_time``."""
    if energy is None or not len(energy):
        return ds
    t = energy["time"].to_numpy(dtype=float)
    ds = ds.assign_coords(energy_time=("energy_time", t, {**_time_attrs(units["t0_s"]),
                                                          "long_name": "time of the energy sample in units of t0"}))
    for col, name in ENERGY_NAMES.items():
        ds[f"energy_{col}"] = ("energy_time", energy[col].to_numpy(dtype=float), {"units": units["e0"], "long_name": name})
    ds["budget_error"] = ("energy_time", energy["budget_error"].to_numpy(dtype=float),
                          {"units": "1", "long_name": "signed energy budget error (E_domain + E_out - E_in) / |E_in|"})
    ds["rejected_steps"] = ("energy_time", energy["rejected_steps"].to_numpy(dtype=np.int64),
                            {"units": "1", "long_name": "cumulative rejected steps"})
    ds["cumulative_particle_steps"] = ("energy_time", energy["particle_steps"].to_numpy(dtype=np.int64),
                                       {"units": "1", "long_name": "cumulative particle-steps"})
    return ds


def _binned_long_name(prefix: str, key: str) -> str:
    where = "r_xy" if prefix == "radial" else "z"
    if key == "count":
        return f"disc particles per {where} bin"
    qty, stat = key.split("_", 1)
    stat = "mean" if stat == "mean" else f"{stat[1:]}th percentile"
    return f"{stat} of the {_QUANTITY_NAMES[qty]} of disc particles per {where} bin"


def emission_line(ds: xr.Dataset, view: str) -> xr.DataArray:
    """The emission-line profile of one view, by its label (``VIEWS``: ``-z``, ``+x``, ``+y``, ``x+y``)."""
    names = [str(v) for v in ds["view_name"].values]
    if view not in names:
        raise ReductionError(f"no view {view!r} in the dataset; views: {', '.join(names)}")
    return ds["emission_line"].isel(view=names.index(view))


def write_dataset(ds: xr.Dataset, path) -> None:
    """Write atomically: a killed job leaves no half-written netCDF under the final name.

    Every variable is zlib-compressed, strings are written as character arrays (CF), and the last snapshot's particle scatter (``particle_*``,
    what the maps and scatter plots draw) is stored in float32: a paper-profile dataset is then
    ~2.3x smaller (4.4 -> 1.9 MB at 35 000 particles), which keeps the shipped results of record
    small; the diagnostics and profiles stay float64.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    encoding = {}
    for name, var in ds.data_vars.items():
        encoding[name] = {"zlib": True, "complevel": 4}
        if name.startswith("particle_") and var.dtype == np.float64:
            encoding[name]["dtype"] = "float32"
    for name, var in ds.variables.items():
        if var.dtype.kind in "OU":  # labels as character arrays: CF-1.8 has no netCDF-4 string type
            encoding.setdefault(name, {})["dtype"] = "S1"
    ds.to_netcdf(tmp, encoding=encoding)
    tmp.replace(path)


def case_axes_coords(axes) -> dict:
    """Scalar coordinates of a case (a ``lmcb.caseid.CaseId`` of the grid) for its dataset."""
    return {"kernel": axes.kernel, "adaptive": axes.adaptive, "dissipation": axes.dissipation,
            "refine": int(axes.refine), "xsph": int(axes.xsph), "gamma": float(axes.gamma),
            "viscosity": axes.m_viscosity, "case_id": axes.case_id}


def combine(paths) -> xr.Dataset:
    """One dataset across cases with the case axes as coordinates: ``ds.sel(kernel="erf", gamma=1.01)``.

    The time-resolved diagnostics and profiles are aligned on the union of the snapshot times
    (NaN where a case has none, e.g. a run that failed early); the per-particle scatter, the
    emission lines, the rates and the energy budget stay in the per-case files.
    """
    parts = []
    for path in paths:
        with open_profiles(path) as ds:
            keep = [v for v in ds.data_vars if "particle" not in ds[v].dims and "view" not in ds[v].dims
                    and "rate_time" not in ds[v].dims and "energy_time" not in ds[v].dims]
            part = ds[keep]
            part = part.drop_vars([c for c in ("view", "view_name", "v_los", "rate_time", "rate_time_s", "energy_time",
                                               "time_s")
                                   if c in part.coords]).load()
        axes = {a: part[a].item() for a in (*CASE_AXES, "case_id") if a in part.coords}
        part = part.drop_vars(list(axes)).expand_dims("case").assign_coords({a: ("case", [v]) for a, v in axes.items()})
        for attr in ("status", "t_reached", "wall_s", "particle_steps"):
            part[attr] = ("case", [ds.attrs.get(attr)])
        parts.append(part)
    if not parts:
        raise ReductionError("combine: no dataset given")
    combined = xr.concat(parts, dim="case", join="outer", combine_attrs="drop_conflicts", coords="different",
                         compat="equals", data_vars="all")
    for axis in CASE_AXES:
        if axis not in combined.coords:
            raise ReductionError(f"combine: dataset without the case coordinate {axis!r}")
    if "t0_s" in combined.attrs and "time" in combined.coords:  # the same t0 for every case (one binary)
        combined = combined.assign_coords(time_s=("time", combined["time"].values * combined.attrs["t0_s"],
                                                  {"units": "s", "long_name": "simulation time"}))
    return combined.set_index(case=list(CASE_AXES))
