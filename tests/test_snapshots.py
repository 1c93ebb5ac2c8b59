"""Tests of the HDF5 snapshot writer and reader (lmcb.engine.snapshots)."""

from __future__ import annotations

import os

import h5py
import numpy as np
import pytest

from lmcb.engine import snapshots
from lmcb.engine.snapshots import (
                                   REQUIRED_FIELDS,
                                   FieldSpec,
                                   SnapshotError,
                                   list_snapshots,
                                   read_snapshot,
                                   snapshot_path,
                                   write_snapshot,
                                   )

# Deliberately non-trivial code units so that each factor exponent matters.
UNITS = {"length_cm": 6.957e10, "mass_g": 1.989e33, "time_s": 1593.0}
CONFIG = "case: test\nparticles: 7\nnested:\n  gamma: 1.6666666666666667\n"


def make_fields(n: int = 7, d: int = 3, seed: int = 0) -> dict[str, np.ndarray]:
    """Random per-particle arrays, with the dtypes the engine would pass."""
    rng = np.random.default_rng(seed)
    return {
        "ParticleIDs": np.arange(n, dtype=np.int64) + 100,
        "Coordinates": rng.normal(size=(n, d)),
        "Velocities": rng.normal(size=(n, d)),
        "Masses": rng.uniform(0.5, 1.5, n),
        "Density": rng.uniform(0.1, 2.0, n),
        "InternalEnergy": rng.uniform(1.0, 3.0, n),
        "SmoothingLength": rng.uniform(0.01, 0.1, n),
        "Pressure": rng.uniform(0.1, 1.0, n),
        "NeighbourCount": rng.integers(20, 80, n).astype(np.int32),
        "Alpha": rng.uniform(0.0, 1.0, n),
        "VelocityDivergence": rng.normal(size=n),
    }


def write(path, fields, **overrides):
    kwargs = dict(
        time=1.25,
        step=42,
        dimension=3,
        case_id="sod-test",
        code_version="0.1.0+test",
        config_yaml=CONFIG,
        units=UNITS,
        box_size=2.0,
    )
    kwargs.update(overrides)
    write_snapshot(path, fields, **kwargs)


def leftovers(directory) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if ".tmp-" in p.name)


def test_round_trip_exact(tmp_path):
    fields = make_fields()
    path = snapshot_path(tmp_path, 3)
    write(path, fields)
    snap = read_snapshot(path)

    assert set(snap) == {"header", "units", "config_yaml", "fields"}
    assert set(snap["fields"]) == set(fields)
    for name, arr in fields.items():
        np.testing.assert_array_equal(snap["fields"][name], arr, err_msg=name)
    assert snap["fields"]["ParticleIDs"].dtype == np.int64
    assert snap["fields"]["NeighbourCount"].dtype == np.int32
    for name in ("Coordinates", "Velocities", "Masses", "Density", "Pressure", "Alpha"):
        assert snap["fields"][name].dtype == np.float64
    assert snap["units"] == UNITS
    assert snap["config_yaml"] == CONFIG
    header = snap["header"]
    assert header["Time"] == 1.25 and isinstance(header["Time"], float)
    assert header["Step"] == 42 and isinstance(header["Step"], int)
    assert header["Dimension"] == 3
    assert header["BoxSize"] == 2.0
    assert header["CaseId"] == "sod-test"
    assert header["CodeVersion"] == "0.1.0+test"


def test_header_gadget_vectors(tmp_path):
    path = tmp_path / "snap.h5"
    write(path, make_fields(n=11))
    header = read_snapshot(path)["header"]
    assert header["NumPart_ThisFile"] == [11, 0, 0, 0, 0, 0]
    assert header["NumPart_Total"] == [11, 0, 0, 0, 0, 0]
    assert header["NumPart_Total_HighWord"] == [0] * 6
    assert header["MassTable"] == [0.0] * 6
    assert header["Redshift"] == 0.0
    assert header["NumFilesPerSnapshot"] == 1
    assert header["Flag_Entropy_ICs"] == 0
    assert header["Omega0"] == 0.0 and header["OmegaLambda"] == 0.0
    assert header["HubbleParam"] == 1.0
    with h5py.File(path, "r") as f:
        for key in ("NumPart_ThisFile", "NumPart_Total", "NumPart_Total_HighWord"):
            assert f["Header"].attrs[key].dtype == np.uint32
        # The aliases yt's Gadget frontend uses to pick up the code units.
        units = f["Units"].attrs
        assert units["UnitLength_in_cm"] == UNITS["length_cm"]
        assert units["UnitMass_in_g"] == UNITS["mass_g"]
        assert units["UnitVelocity_in_cm_per_s"] == UNITS["length_cm"] / UNITS["time_s"]


@pytest.mark.parametrize("shape", ["column", "flat"])
def test_one_dimensional_input_padded(tmp_path, shape):
    fields = make_fields(n=5, d=1)
    if shape == "flat":
        fields["Coordinates"] = fields["Coordinates"][:, 0]
        fields["Velocities"] = fields["Velocities"][:, 0]
    path = tmp_path / "snap.h5"
    write(path, fields, dimension=1)
    snap = read_snapshot(path)
    assert snap["header"]["Dimension"] == 1
    for name in ("Coordinates", "Velocities"):
        stored = snap["fields"][name]
        assert stored.shape == (5, 3)
        np.testing.assert_array_equal(stored[:, 0], np.reshape(fields[name], (5, -1))[:, 0])
        np.testing.assert_array_equal(stored[:, 1:], 0.0)


def test_two_dimensional_input_padded(tmp_path):
    fields = make_fields(n=4, d=2)
    path = tmp_path / "snap.h5"
    write(path, fields, dimension=2)
    coords = read_snapshot(path)["fields"]["Coordinates"]
    np.testing.assert_array_equal(coords[:, :2], fields["Coordinates"])
    np.testing.assert_array_equal(coords[:, 2], 0.0)


def test_fewer_columns_than_dimension_refused(tmp_path):
    with pytest.raises(ValueError, match="Coordinates.*3-dimensional"):
        write(tmp_path / "snap.h5", make_fields(d=2), dimension=3)


def test_dataset_attributes_and_cgs_factors(tmp_path):
    L, M, T = UNITS["length_cm"], UNITS["mass_g"], UNITS["time_s"]
    expected = {
        "ParticleIDs": (1.0, "1"),
        "Coordinates": (L, "cm"),
        "Velocities": (L / T, "cm/s"),
        "Masses": (M, "g"),
        "Density": (M / L**3, "g/cm^3"),
        "InternalEnergy": (L**2 / T**2, "erg/g"),
        "SmoothingLength": (L, "cm"),
        "Pressure": (M / (L * T**2), "erg/cm^3"),
        "NeighbourCount": (1.0, "1"),
        "Alpha": (1.0, "1"),
        "VelocityDivergence": (1.0 / T, "1/s"),
    }
    path = tmp_path / "snap.h5"
    write(path, make_fields())
    with h5py.File(path, "r") as f:
        part = f["PartType0"]
        assert set(part) == set(expected)
        for name, (factor, unit) in expected.items():
            attrs = part[name].attrs
            assert attrs["cgs_conversion_factor"] == pytest.approx(factor, rel=1e-14), name
            swift = attrs["Conversion factor to CGS (not including cosmological corrections)"]
            assert swift == attrs["cgs_conversion_factor"]
            assert attrs["units"] == unit
            assert isinstance(attrs["description"], str) and attrs["description"]
            # Contiguous, unfiltered storage, as promised for speed.
            assert part[name].chunks is None and part[name].compression is None


def test_missing_required_field_refused(tmp_path):
    fields = make_fields()
    del fields["Pressure"]
    path = tmp_path / "snap.h5"
    with pytest.raises(ValueError, match="Pressure") as info:
        write(path, fields)
    # The message lists the whole required set, not only the missing key.
    for name in REQUIRED_FIELDS:
        assert name in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_length_mismatch_refused(tmp_path):
    fields = make_fields(n=6)
    fields["Density"] = fields["Density"][:-1]
    with pytest.raises(ValueError, match="particle count"):
        write(tmp_path / "snap.h5", fields)
    assert list(tmp_path.iterdir()) == []


def test_non_integer_ids_refused(tmp_path):
    fields = make_fields()
    fields["ParticleIDs"] = fields["ParticleIDs"].astype(np.float64)
    with pytest.raises(ValueError, match="ParticleIDs.*integer"):
        write(tmp_path / "snap.h5", fields)


def test_unknown_field_needs_spec(tmp_path):
    fields = make_fields()
    fields["Vorticity"] = np.ones(7)
    path = tmp_path / "snap.h5"
    with pytest.raises(ValueError, match="Vorticity"):
        write(path, fields)
    spec = FieldSpec("Magnitude of the velocity curl", "1/s", (0, 0, -1))
    write(path, fields, field_specs={"Vorticity": spec})
    with h5py.File(path, "r") as f:
        attrs = f["PartType0/Vorticity"].attrs
        assert attrs["cgs_conversion_factor"] == pytest.approx(1.0 / UNITS["time_s"])


def test_failed_write_leaves_no_file(tmp_path, monkeypatch):
    real = h5py.Group.create_dataset
    calls = []

    def failing(self, name, *args, **kwargs):
        # Fail mid-way through PartType0, after the file and header exist.
        calls.append(name)
        if len(calls) == 4:
            raise OSError("simulated disk failure")
        return real(self, name, *args, **kwargs)

    monkeypatch.setattr(h5py.Group, "create_dataset", failing)
    path = snapshot_path(tmp_path, 0)
    with pytest.raises(OSError, match="simulated disk failure"):
        write(path, make_fields())
    assert len(calls) == 4
    assert not path.exists()
    assert leftovers(path.parent) == []


def test_failed_write_keeps_existing_snapshot(tmp_path, monkeypatch):
    path = snapshot_path(tmp_path, 0)
    write(path, make_fields(seed=1))
    before = path.read_bytes()

    def failing(*args, **kwargs):
        raise RuntimeError("interrupted")

    monkeypatch.setattr(snapshots, "_write_dataset", failing)
    with pytest.raises(RuntimeError, match="interrupted"):
        write(path, make_fields(seed=2), step=43)
    assert path.read_bytes() == before
    assert leftovers(path.parent) == []
    masses = read_snapshot(path)["fields"]["Masses"]
    np.testing.assert_array_equal(masses, make_fields(seed=1)["Masses"])


def test_overwrite_replaces_snapshot(tmp_path):
    path = tmp_path / "snap.h5"
    write(path, make_fields(seed=1), step=1)
    write(path, make_fields(seed=2), step=2)
    snap = read_snapshot(path)
    assert snap["header"]["Step"] == 2
    np.testing.assert_array_equal(snap["fields"]["Density"], make_fields(seed=2)["Density"])


def test_truncated_file_refused(tmp_path):
    path = tmp_path / "snap.h5"
    write(path, make_fields(n=200))
    size = path.stat().st_size
    with open(path, "r+b") as fh:
        fh.truncate(size // 2)
    with pytest.raises(SnapshotError, match=str(path)):
        read_snapshot(path)


def test_not_hdf5_refused(tmp_path):
    path = tmp_path / "snap.h5"
    path.write_bytes(b"this is not an HDF5 file\n" * 10)
    with pytest.raises(SnapshotError, match=str(path)):
        read_snapshot(path)


def test_missing_file_raises_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError):
        read_snapshot(tmp_path / "absent.h5")


def test_missing_group_or_dataset_refused(tmp_path):
    path = tmp_path / "snap.h5"
    write(path, make_fields())
    with h5py.File(path, "a") as f:
        del f["PartType0/SmoothingLength"]
    with pytest.raises(SnapshotError, match="SmoothingLength"):
        read_snapshot(path)
    with h5py.File(path, "a") as f:
        del f["Header"]
    with pytest.raises(SnapshotError, match="Header"):
        read_snapshot(path)


def test_length_disagreeing_with_header_refused(tmp_path):
    path = tmp_path / "snap.h5"
    write(path, make_fields(n=7))
    with h5py.File(path, "a") as f:
        numpart = f["Header"].attrs["NumPart_ThisFile"]
        numpart[0] = 8
        f["Header"].attrs["NumPart_ThisFile"] = numpart
    with pytest.raises(SnapshotError, match="NumPart_ThisFile"):
        read_snapshot(path)


def test_snapshot_path_format(tmp_path):
    assert snapshot_path(tmp_path, 7) == tmp_path / "snapshots" / "snap_00007.h5"
    assert snapshot_path(str(tmp_path), 12345).name == "snap_12345.h5"
    with pytest.raises(ValueError):
        snapshot_path(tmp_path, -1)


def test_list_snapshots_sorted_and_ignores_temp_files(tmp_path):
    assert list_snapshots(tmp_path) == []
    for index in (10, 2, 0):
        write(snapshot_path(tmp_path, index), make_fields(n=3), step=index)
    snapdir = tmp_path / "snapshots"
    (snapdir / f"snap_00003.h5.tmp-{os.getpid()}").write_bytes(b"partial")
    (snapdir / "snap_00004.h5.tmp-1-abcd").write_bytes(b"partial")
    (snapdir / "notes.txt").write_text("not a snapshot")
    assert list_snapshots(tmp_path) == [snapshot_path(tmp_path, i) for i in (0, 2, 10)]


def test_invalid_units_refused(tmp_path):
    with pytest.raises(ValueError, match="time_s"):
        write(tmp_path / "snap.h5", make_fields(), units={"length_cm": 1.0, "mass_g": 1.0})
    with pytest.raises(ValueError, match="mass_g"):
        write(tmp_path / "snap.h5", make_fields(), units={**UNITS, "mass_g": -1.0})


def test_to_xarray(tmp_path):
    pytest.importorskip("xarray")
    fields = make_fields(n=6)
    path = tmp_path / "snap.h5"
    write(path, fields)
    ds = snapshots.to_xarray(path)
    assert ds.sizes["particle"] == 6
    assert ds["Coordinates"].dims == ("particle", "axis")
    np.testing.assert_array_equal(ds["Density"].values, fields["Density"])
    np.testing.assert_array_equal(ds["ParticleIDs"].values, fields["ParticleIDs"])
    assert ds["Pressure"].attrs["units"] == "erg/cm^3"
    assert ds.attrs["CaseId"] == "sod-test"
    assert ds.attrs["config_yaml"] == CONFIG
