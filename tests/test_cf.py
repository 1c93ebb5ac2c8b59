"""Profile datasets are CF-1.8 clean: ``cfchecks`` (the cfchecker package) reports no error and no
warning on one (the datasets' conventions: ``lmcb.analysis.reduce``'s docstring).

cfchecks downloads the CF tables at start-up; offline, it is given the stand-ins of
tests/data/cf/ (README.md there: the datasets use no standard name, area type or region, so no
rule goes unchecked). It needs UDUNITS-2 (Debian's libudunits2-0, through cfunits): without it the
test skips and says so. The dataset is the smoke pipeline's, when tests/test_pipeline.py ran in this
process, else one reduced here from a synthetic run through the same writer.
"""
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import GRID_FILE, ROOT, SESSION_OUTPUTS

TABLES = ROOT / "tests" / "data" / "cf"


def _cfchecks():
    exe = Path(sys.executable).with_name("cfchecks")
    exe = str(exe) if exe.exists() else shutil.which("cfchecks")
    if not exe:
        pytest.skip("cfchecks is not installed (the cfchecker package of the test extra)")
    try:
        import cfunits  # noqa: F401  (loads libudunits2 at import)
    except Exception as exc:  # OSError, or cfunits' own error naming the library
        pytest.skip(f"cfchecks needs UDUNITS-2 (Debian: apt-get install libudunits2-0): {exc}")
    return exe


def _synthetic_dataset(tmp_path):
    from test_reduce import keplerian_ring, write_run

    from lmcb.analysis.reduce import case_axes_coords, reduce_run, write_dataset
    from lmcb.study.grid import Grid

    rng = np.random.default_rng(7)
    run = tmp_path / "smoke" / "cubic-const-av-g1.1-inviscid"
    write_run(run, [(float(k), *keplerian_ring(600, r, 0.05, 0.15, rng)) for k, r in enumerate((0.15, 0.2))])
    path = tmp_path / "profiles.nc"
    write_dataset(reduce_run(run, profile="smoke", axes=case_axes_coords(Grid.load(GRID_FILE).parse(run.name))), path)
    return path


def _check(exe, path):
    res = subprocess.run([exe, "-v", "1.8", "-s", str(TABLES / "cf-standard-name-table.xml"),
                          "-a", str(TABLES / "area-type-table.xml"), "-r", str(TABLES / "standardized-region-list.xml"),
                          str(path)], capture_output=True, text=True, timeout=300)
    out = res.stdout + res.stderr
    counts = {k: int(n) for k, n in re.findall(r"^(ERRORS detected|WARNINGS given): (\d+)", out, flags=re.M)}
    assert set(counts) == {"ERRORS detected", "WARNINGS given"}, out[-3000:]
    problems = [line for line in out.splitlines() if line.startswith(("ERROR", "WARN"))]
    assert counts == {"ERRORS detected": 0, "WARNINGS given": 0}, "\n".join(problems) or out[-3000:]


def test_cfchecks_finds_no_error_in_a_profile_dataset(tmp_path):
    exe = _cfchecks()
    smoke = SESSION_OUTPUTS.get("smoke_results")
    path = (smoke / "smoke" / "cubic-const-av-g1.1-inviscid" / "profiles.nc") if smoke else _synthetic_dataset(tmp_path)
    _check(exe, path)


def test_cfchecks_catches_what_it_is_for(tmp_path):
    """The check can fail: a string-valued dimension coordinate (the old ``view``) and a scaled time
    unit without a reference are reported."""
    import xarray as xr

    exe = _cfchecks()
    ds = xr.Dataset({"line": (("view",), np.ones(2), {"units": "1", "long_name": "line"})},
                    coords={"view": ("view", ["-z", "+x"])}, attrs={"Conventions": "CF-1.8"})
    ds["view"].attrs["long_name"] = "view"
    path = tmp_path / "bad.nc"
    ds.to_netcdf(path)
    with pytest.raises(AssertionError, match="ERROR"):
        _check(exe, path)


def test_every_variable_has_a_long_name_and_numeric_dimensions(tmp_path):
    """The rules CF asks of our datasets, checked without cfchecks (it runs wherever xarray does)."""
    import xarray as xr

    with xr.open_dataset(_synthetic_dataset(tmp_path)) as ds:
        for name in [*ds.data_vars, *ds.coords]:
            assert ds[name].attrs.get("long_name"), name
            if ds[name].dtype.kind in "fi" and "flag_values" not in ds[name].attrs:
                assert "units" in ds[name].attrs, name
        for dim in ds.dims:
            if dim in ds.coords:
                assert ds[dim].dtype.kind in "fiu", (dim, ds[dim].dtype)
        assert ds["gamma"].attrs["units"] == "1" and ds["time"].attrs["units"] == "1"
        assert ds["time_s"].attrs["units"] == "s" and "since" not in ds["time"].attrs["units"]
        assert ds["view"].attrs["flag_meanings"].split() == ["minus_z_face_on", "plus_x_edge_on", "plus_y_edge_on",
                                                             "x_plus_y_edge_on"]
