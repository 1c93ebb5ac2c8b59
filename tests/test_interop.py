"""Snapshots open unchanged in generic readers (yt, pynbody), and export to Phantom's dump (sarracen).

SPEC §10: "Generic readers must open a snapshot unchanged: yt (Gadget HDF5 frontend) and
pynbody at least -- tested."  Each snapshot here is written by the engine's own writer
(lmcb.engine.snapshots.write_snapshot) with a resolved scene as its Config, then read back by the
other tool and compared with what was written.  The readers are test-only dependencies
(pyproject's ``test`` extras); each test skips if its reader is missing.

Precision stated per reader:
- yt and pynbody return the stored float64 values bit for bit in code units; converted to cgs
  they equal value * factor to a few ulp (rtol 1e-14).
- The Phantom dump is double precision (default real = real*8): positions, velocities, h, u
  and rho come back bit for bit; alpha, divv and per-particle masses are real*4 records, as in
  Phantom's own dumps, so they come back as float32(value) (relative rounding <= 2**-24).
"""
from __future__ import annotations

import argparse
import warnings

import numpy as np
import pytest

from lmcb.engine.scene import dump, load_scene
from lmcb.engine.snapshots import read_snapshot, write_snapshot
from conftest import SCENES

# Code units of the binary (solar radius, solar mass, and a time unit): every factor matters.
UNITS = {"length_cm": 6.957e10, "mass_g": 1.989e33, "time_s": 1593.0}
L, M, T = UNITS["length_cm"], UNITS["mass_g"], UNITS["time_s"]
TIME = 1.25
N = 200
RTOL = 1e-14


def _fields(n=N, seed=3, equal_mass=True, lo=-1.0, hi=1.0):
    rng = np.random.default_rng(seed)
    mass = np.full(n, 1.0 / n) if equal_mass else rng.uniform(0.5, 1.5, n) / n
    return {
        "ParticleIDs": np.arange(n, dtype=np.int64) * 7 + 3,
        "Coordinates": rng.uniform(lo, hi, (n, 3)),
        "Velocities": rng.normal(size=(n, 3)),
        "Masses": mass,
        "Density": rng.uniform(0.1, 2.0, n),
        "InternalEnergy": rng.uniform(1.0, 3.0, n),
        "SmoothingLength": rng.uniform(0.05, 0.2, n),
        "Pressure": rng.uniform(0.1, 1.0, n),
        "NeighbourCount": rng.integers(20, 80, n).astype(np.int32),
        "VelocityDivergence": rng.normal(size=n),
        "Alpha": rng.uniform(0.1, 1.0, n),
    }


def _write(path, fields, overrides=(), box_size=0.0):
    scene = load_scene(SCENES / "blob.yaml", list(overrides))
    write_snapshot(path, fields, time=TIME, step=17, dimension=scene["dimension"], case_id="blob-interop",
                   code_version="0.1.0+interop", config_yaml=dump(scene), units=UNITS, box_size=box_size)
    return path


@pytest.fixture
def snap(tmp_path):
    fields = _fields()
    return _write(tmp_path / "snap_00001.h5", fields), fields


# --------------------------------------------------------------------------------------------
# yt
# --------------------------------------------------------------------------------------------


def test_yt_opens_unchanged_with_gadget_hdf5_frontend(snap):
    yt = pytest.importorskip("yt")
    from yt.frontends.gadget.data_structures import GadgetHDF5Dataset

    path, fields = snap
    ds = yt.load(str(path))
    assert isinstance(ds, GadgetHDF5Dataset) and ds.dataset_type == "gadget_hdf5"
    assert not ds.cosmological_simulation
    ad = ds.all_data()
    # The stored code-unit values, bit for bit.
    pairs = {"Density": "Density", "Coordinates": "Coordinates", "particle_position": "Coordinates",
             "Masses": "Masses", "particle_mass": "Masses", "SmoothingLength": "SmoothingLength",
             "smoothing_length": "SmoothingLength", "Velocities": "Velocities",
             "InternalEnergy": "InternalEnergy", "Pressure": "Pressure"}
    for yt_name, name in pairs.items():
        np.testing.assert_array_equal(ad["PartType0", yt_name].d, fields[name], err_msg=yt_name)
    assert str(ad["PartType0", "Density"].units) == "code_mass/code_length**3"
    # yt gives every field as float64, so the int64 IDs survive exactly only below 2**53.
    np.testing.assert_array_equal(ad["PartType0", "ParticleIDs"].d, fields["ParticleIDs"])
    assert float(ds.current_time.d) == TIME
    # Without unit_base the Gadget frontend does not read /Units: it assumes GADGET's defaults.
    assert float(ds.length_unit.to("kpc").d) == pytest.approx(1.0)


def test_yt_with_unit_base_gives_cgs(snap):
    yt = pytest.importorskip("yt")
    from lmcb.engine.export import yt_load_kwargs

    path, fields = snap
    ds = yt.load(str(path), **yt_load_kwargs(path))
    assert float(ds.length_unit.to("cm").d) == pytest.approx(L, rel=RTOL)
    assert float(ds.mass_unit.to("g").d) == pytest.approx(M, rel=RTOL)
    assert float(ds.time_unit.to("s").d) == pytest.approx(T, rel=RTOL)
    assert float(ds.current_time.to("s").d) == pytest.approx(TIME * T, rel=RTOL)
    ad = ds.all_data()
    expected = {
        ("Density", "g/cm**3"): fields["Density"] * M / L**3,
        ("Coordinates", "cm"): fields["Coordinates"] * L,
        ("Masses", "g"): fields["Masses"] * M,
        ("SmoothingLength", "cm"): fields["SmoothingLength"] * L,
        ("Velocities", "cm/s"): fields["Velocities"] * L / T,
        ("InternalEnergy", "erg/g"): fields["InternalEnergy"] * L**2 / T**2,
    }
    for (name, unit), value in expected.items():
        np.testing.assert_allclose(ad["PartType0", name].to(unit).d, value, rtol=RTOL, atol=0, err_msg=name)
    # The SPH density field yt builds is the stored one (no re-estimate).
    np.testing.assert_allclose(ad["gas", "density"].to("g/cm**3").d, expected[("Density", "g/cm**3")], rtol=RTOL)


def test_yt_periodic_box_off_the_origin(tmp_path):
    yt = pytest.importorskip("yt")
    from lmcb.engine.export import yt_load_kwargs

    fields = _fields(lo=-0.5, hi=0.5)
    path = _write(tmp_path / "snap_00000.h5", fields, box_size=1.0,
                  overrides=["boundaries.periodic=true", "boundaries.box_lo=[-0.5,-0.5,-0.5]",
                             "boundaries.box_hi=[0.5,0.5,0.5]"])
    kwargs = yt_load_kwargs(path)
    assert kwargs["bounding_box"] == [[-0.5, 0.5]] * 3
    ds = yt.load(str(path), **kwargs)
    np.testing.assert_array_equal(ds.domain_left_edge.d, [-0.5] * 3)
    np.testing.assert_array_equal(ds.domain_right_edge.d, [0.5] * 3)
    np.testing.assert_array_equal(ds.all_data()["PartType0", "Coordinates"].d, fields["Coordinates"])


# --------------------------------------------------------------------------------------------
# pynbody
# --------------------------------------------------------------------------------------------


def test_pynbody_opens_unchanged(snap):
    pynbody = pytest.importorskip("pynbody")
    path, fields = snap
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        s = pynbody.load(str(path))
        g = s.gas
        arrays = {k: g[k] for k in ("rho", "pos", "mass", "smooth", "vel", "u", "iord", "Pressure")}
    assert type(s).__name__ == "GadgetHDFSnap"
    assert len(s) == N and len(g) == N and s.families() == [pynbody.family.gas]
    # No unit guessing: every array's units come from the file (VarDescription) and no
    # cosmological a or h factor is assumed (aexp-/h-scale-exponent = 0).
    unit_warnings = [str(w.message) for w in caught
                     if "cosmological" in str(w.message) or "infer units" in str(w.message)]
    assert unit_warnings == []
    pairs = {"rho": "Density", "pos": "Coordinates", "mass": "Masses", "smooth": "SmoothingLength",
             "vel": "Velocities", "u": "InternalEnergy", "iord": "ParticleIDs", "Pressure": "Pressure"}
    for key, name in pairs.items():
        np.testing.assert_array_equal(np.asarray(arrays[key]), fields[name], err_msg=key)
    cgs = {"rho": ("g cm**-3", M / L**3), "pos": ("cm", L), "mass": ("g", M), "smooth": ("cm", L),
           "vel": ("cm s**-1", L / T), "u": ("erg g**-1", L**2 / T**2), "Pressure": ("g cm**-1 s**-2", M / (L * T**2))}
    for key, (unit, factor) in cgs.items():
        np.testing.assert_allclose(np.asarray(arrays[key].in_units(unit)), fields[pairs[key]] * factor,
                                   rtol=RTOL, atol=0, err_msg=key)
    # The time, from Header/Time_GYR (else pynbody would compute a cosmic age).
    assert float(s.properties["time"].in_units("s")) == pytest.approx(TIME * T, rel=RTOL)


# --------------------------------------------------------------------------------------------
# Phantom dump through sarracen
# --------------------------------------------------------------------------------------------


def _read_phantom(path):
    sarracen = pytest.importorskip("sarracen")
    return sarracen.read_phantom(str(path))


def test_phantom_export_round_trip(snap, tmp_path):
    pytest.importorskip("sarracen")
    from lmcb.engine.export import export_phantom

    path, fields = snap
    out = export_phantom(path, tmp_path / "dump_00001")
    sdf = _read_phantom(out)
    assert len(sdf) == N
    # Double-precision dump: the float64 values come back bit for bit.
    assert sdf.params["def_real_dtype"] is np.float64
    for col, name, axis in (("x", "Coordinates", 0), ("y", "Coordinates", 1), ("z", "Coordinates", 2),
                            ("vx", "Velocities", 0), ("vy", "Velocities", 1), ("vz", "Velocities", 2)):
        np.testing.assert_array_equal(sdf[col].to_numpy(), fields[name][:, axis], err_msg=col)
    for col, name in (("h", "SmoothingLength"), ("u", "InternalEnergy"), ("rho", "Density"),
                      ("iorig", "ParticleIDs")):
        np.testing.assert_array_equal(sdf[col].to_numpy(), fields[name], err_msg=col)
    assert sdf["iorig"].dtype == np.int64 and sdf["h"].dtype == np.float64
    # real*4 records, as Phantom writes alpha and divv.
    for col, name in (("alpha", "Alpha"), ("divv", "VelocityDivergence")):
        assert sdf[col].dtype == np.float32
        np.testing.assert_array_equal(sdf[col].to_numpy(), fields[name].astype(np.float32), err_msg=col)
        np.testing.assert_allclose(sdf[col].to_numpy(), fields[name], rtol=2.0**-24, atol=0, err_msg=col)
    assert "m" not in sdf.columns  # equal masses: one massoftype, as Phantom stores them
    p = sdf.params
    assert p["massoftype"] == fields["Masses"][0] and p["mass"] == fields["Masses"][0]
    assert p["npartoftype"] == N and p["nparttot"] == N
    assert p["time"] == TIME
    assert p["gamma"] == pytest.approx(5.0 / 3.0, rel=1e-15) and p["ieos"] == 2
    assert (p["udist"], p["umass"], p["utime"]) == (L, M, T)
    assert p["umagfd"] == pytest.approx(np.sqrt(4 * np.pi * M / L) / T, rel=1e-15)
    assert p["h_scale"] == 1.0  # cubic kernel: support 2h, as in Phantom
    assert p["hfact"] == pytest.approx(np.median(fields["SmoothingLength"] * (fields["Density"] / fields["Masses"]) ** (1 / 3)))
    assert p["file_identifier"].startswith("FT:Phantom:")
    # sarracen uses the engine's density and mass for its interpolation.
    assert sdf.rhocol == "rho" and sdf.hcol == "h"


def test_phantom_export_unequal_masses_and_kernel_support(tmp_path):
    pytest.importorskip("sarracen")
    from lmcb.engine.export import export_phantom

    fields = _fields(equal_mass=False)
    path = _write(tmp_path / "snap_00002.h5", fields, overrides=["physics.kernel=wendland_c2"])
    with pytest.warns(UserWarning, match="particle masses differ"):
        out = export_phantom(path, tmp_path / "out" / "dump_00002")
    sdf = _read_phantom(out)
    # real*4, so that splash reads it after filling the masses from massoftype.
    assert sdf["m"].dtype == np.float32
    np.testing.assert_array_equal(sdf["m"].to_numpy(), fields["Masses"].astype(np.float32))
    np.testing.assert_allclose(sdf["m"].to_numpy(), fields["Masses"], rtol=2.0**-24, atol=0)
    assert sdf.mcol == "m"
    assert sdf.params["massoftype"] == pytest.approx(fields["Masses"].mean(), rel=1e-15)
    # Wendland C2 has support h in the engine, 2h in Phantom: h is halved (exactly, a power of 2).
    assert sdf.params["h_scale"] == 0.5
    np.testing.assert_array_equal(sdf["h"].to_numpy(), 0.5 * fields["SmoothingLength"])


def test_phantom_export_periodic_box(tmp_path):
    pytest.importorskip("sarracen")
    from lmcb.engine.export import export_phantom

    path = _write(tmp_path / "snap_00000.h5", _fields(lo=-0.5, hi=0.5), box_size=1.0,
                  overrides=["boundaries.periodic=true", "boundaries.box_lo=[-0.5,-0.5,-0.5]",
                             "boundaries.box_hi=[0.5,0.5,0.5]"])
    p = _read_phantom(export_phantom(path, tmp_path / "dump_00000")).params
    assert [p[k] for k in ("xmin", "xmax", "ymin", "ymax", "zmin", "zmax")] == [-0.5, 0.5] * 3


def test_phantom_export_is_deterministic(snap, tmp_path):
    pytest.importorskip("sarracen")
    from lmcb.engine.export import export_phantom

    path, _ = snap
    a = export_phantom(path, tmp_path / "a_00001").read_bytes()
    b = export_phantom(path, tmp_path / "b_00001").read_bytes()
    assert a == b


def test_export_cli(snap, tmp_path, capsys):
    pytest.importorskip("sarracen")
    from lmcb.engine import export

    parser = argparse.ArgumentParser(prog="lmcb")
    export.add_parser(parser.add_subparsers(dest="command", required=True))
    path, fields = snap
    out = tmp_path / "cli" / "dump_00001"
    args = parser.parse_args(["export", str(path), "--format", "phantom", "--out", str(out)])
    assert args.func(args) == 0
    np.testing.assert_array_equal(_read_phantom(out)["u"].to_numpy(), fields["InternalEnergy"])
    assert sorted(p.name for p in out.parent.iterdir()) == ["dump_00001"]  # no temporary left

    missing = parser.parse_args(["export", str(tmp_path / "nope.h5"), "--out", str(tmp_path / "x")])
    assert missing.func(missing) == export.EXIT_CONFIG
    assert "no such snapshot" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
    with pytest.raises(SystemExit):
        parser.parse_args(["export", str(path), "--format", "gadget", "--out", str(out)])


def test_snapshot_reader_unchanged_by_interop_attributes(snap):
    """The attributes added for yt/pynbody do not disturb the engine's own reader."""
    path, fields = snap
    data = read_snapshot(path)
    for name, arr in fields.items():
        np.testing.assert_array_equal(data["fields"][name], arr, err_msg=name)
    assert data["header"]["Time_GYR"] == pytest.approx(TIME * T / 3.15576e16, rel=1e-15)


def test_engine_run_snapshot_in_all_three_readers(tmp_path):
    """End to end: a snapshot of a real (tiny) run, as `lmcb run` writes it, in yt, pynbody and sarracen."""
    yt = pytest.importorskip("yt")
    pynbody = pytest.importorskip("pynbody")
    pytest.importorskip("sarracen")
    from lmcb.engine.export import export_phantom, yt_load_kwargs
    from lmcb.engine.run import run_scene
    from lmcb.engine.snapshots import list_snapshots

    record = run_scene(SCENES / "blob.yaml", tmp_path / "run",
                       overrides=["initial_conditions.n=300", "time.t_end=0.02", "output.dt_snapshot=0.02"])
    assert record["status"] == "completed"
    path = list_snapshots(tmp_path / "run")[-1]
    f = read_snapshot(path)["fields"]
    n = len(f["ParticleIDs"])

    ad = yt.load(str(path), **yt_load_kwargs(path)).all_data()
    for name in ("Density", "Coordinates", "Masses", "SmoothingLength", "InternalEnergy"):
        np.testing.assert_array_equal(ad["PartType0", name].d, f[name], err_msg=f"yt {name}")

    g = pynbody.load(str(path)).gas
    assert len(g) == n
    for key, name in (("rho", "Density"), ("pos", "Coordinates"), ("mass", "Masses"), ("smooth", "SmoothingLength")):
        np.testing.assert_array_equal(np.asarray(g[key]), f[name], err_msg=f"pynbody {key}")

    sdf = _read_phantom(export_phantom(path, tmp_path / "blob_00001"))
    assert len(sdf) == n and sdf.params["massoftype"] == f["Masses"][0]
    np.testing.assert_array_equal(sdf[["x", "y", "z"]].to_numpy(), f["Coordinates"])
    np.testing.assert_array_equal(sdf["h"].to_numpy(), f["SmoothingLength"])
    np.testing.assert_array_equal(sdf["u"].to_numpy(), f["InternalEnergy"])
