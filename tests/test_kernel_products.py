"""Tests of lmcb.analysis.kernel_products: Table A.1 and the data of Figs. A.40/A.41."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from lmcb.analysis import kernel_products as kp


@pytest.fixture(scope="module")
def table():
    return kp.table_a1()


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    outdir = tmp_path_factory.mktemp("kernel_products")
    files = kp.write_table_a1(outdir)
    files.update(kp.write_kernel_figures(outdir))
    return outdir, files


# --- Table A.1 --------------------------------------------------------------------------
#: Entries above round-off that reproduce the paper to 4 significant digits.
#: (label, dx/h, printed value).
MATCHING = [
    ("W1", 0.5, -1.5625000e-2),
    ("W2", 0.5, -9.7656250e-4),
    ("Werf_2h", 0.5, 1.1616349e-3),
    ("Werf_2h", 0.2, 2.8848052e-3),
    ("Werf_2h", 0.1, 3.7131906e-3),
    ("Werf_2h", 0.05, 4.1782260e-3),
    ("Werf_2h", 1.0 / 30.0, 4.3407679e-3),
    ("Werf_2h", 0.025, 4.4238567e-3),
]


@pytest.mark.parametrize(("label", "dx", "printed"), MATCHING, ids=lambda v: str(v))
def test_entries_match_paper_to_4_digits(table, label, dx, printed):
    ours = table.loc[dx, label]
    assert table.loc[dx, f"{label}_paper"] == printed
    assert kp.agree_to_digits(ours, printed, 4), (ours, printed)


def test_werf_row_labelled_001_is_the_002_sum(table):
    printed = table.loc[0.01, "Werf_2h_paper"]
    assert printed == 4.4740438e-3
    assert kp.agree_to_digits(kp.summation_error("erf", 0.02, 2.0), printed, 4)
    assert not kp.agree_to_digits(table.loc[0.01, "Werf_2h"], printed, 2)
    # The comparison column of that row uses the 0.02 sum.
    assert abs(table.loc[0.01, "Werf_2h_rel_diff"]) < 1e-4


#: Entries just above round-off that do NOT match to 4 digits: the float32 grain of the
#: paper (2^-24 ~ 6e-8) is comparable with them. They match our exact value to 2 digits
#: and lie within a few grains of it.
NON_MATCHING = [
    ("W2", 0.2, -2.4914742e-5),
    ("W2", 0.1, -1.5497208e-6),
    ("W1", 0.2, -4.0006638e-4),
    ("W1", 0.1, -2.4914742e-5),
    ("W1", 0.05, -1.5497208e-6),
]


@pytest.mark.parametrize(("label", "dx", "printed"), NON_MATCHING, ids=lambda v: str(v))
def test_entries_near_round_off_differ_by_float32_grains(table, label, dx, printed):
    ours = table.loc[dx, label]
    assert not kp.agree_to_digits(ours, printed, 4)
    assert kp.agree_to_digits(ours, printed, 2)
    assert abs(ours - printed) <= 2 * kp.FLOAT32_GRAIN


def test_polynomial_columns_are_exact_euler_maclaurin(table):
    for label in ("W3", "W2", "W1"):
        for dx in table.index:
            expected = kp.euler_maclaurin_error(label, dx)
            assert table.loc[dx, label] == pytest.approx(expected, rel=1e-6, abs=1e-15)


def test_paper_entries_are_float32_multiples_of_2_pow_minus_24(table):
    for label in kp.TABLE_A1_COLUMNS:
        grains = (table[f"{label}_paper"] / kp.FLOAT32_GRAIN).to_numpy()
        # Printed to 8 digits, so a multiple of 2^-24 shows to ~1e-7 relative.
        assert np.all(np.abs(grains - np.round(grains)) <= 1e-5 * np.maximum(1.0, np.abs(grains)))


def test_float32_emulation_within_few_grains_of_every_printed_entry(table):
    assert kp._float32_grains(table) <= 6


def test_round_off_entries_are_not_compared(table):
    for label in kp.TABLE_A1_COLUMNS:
        noise = table[f"{label}_paper"].abs() <= kp.FLOAT32_NOISE
        assert table.loc[noise, f"{label}_rel_diff"].isna().all()
        assert table.loc[~noise, f"{label}_rel_diff"].notna().all()
    assert table["W3_rel_diff"].isna().all() and table["Werf_4h_rel_diff"].isna().all()


def test_werf_2h_approaches_erfc2(table):
    # The window loses erfc(2); the O(dx^4) remainder is below 1e-4 relative for dx <= 0.1.
    for dx in table.index[table.index <= 0.1]:
        assert table.loc[dx, "Werf_2h"] == pytest.approx(kp.werf_2h_asymptote(dx), rel=1e-4)
    assert kp.werf_2h_spacing(kp.summation_error("erf", 0.02, 2.0)) == pytest.approx(0.02, rel=1e-3)


def test_grid_reaches_window_edge():
    for dx in kp.TABLE_A1_SPACINGS:
        x = kp.grid_offsets(dx, 2.0)
        assert x[0] == pytest.approx(-2.0) and x[-1] == pytest.approx(2.0)
        assert x.size == 2 * round(2.0 / dx) + 1
    with pytest.raises(ValueError):
        kp.grid_offsets(0.3, 1.0)


def test_notes_present(table):
    notes = table.attrs["notes"]
    assert len(notes) >= 3 and all(isinstance(n, str) and n for n in notes)
    text = " ".join(notes)
    assert "2^-24" in text and "float32" in text                     # (a)
    assert "0.02" in text and "4.4740438e-3" in text                 # (b)
    assert f"{math.erfc(4.0):.4e}" in text and "2.769e-9" in text   # (c)


def test_table_files(written, table):
    _outdir, files = written
    csv = pd.read_csv(files["csv"], index_col="dx_over_h")
    assert list(csv.columns) == list(table.columns)
    np.testing.assert_allclose(csv["Werf_2h"], table["Werf_2h"], rtol=1e-9)
    md = files["md"].read_text()
    assert md.startswith("# Table A.1") and "| W3 (A.22) |" in md
    assert all(note in md for note in table.attrs["notes"])


# --- Figs. A.40 / A.41 ------------------------------------------------------------------
@pytest.mark.parametrize("dim", [1, 3])
def test_profiles_dataset(dim):
    ds = kp.kernel_profiles(dim)
    assert list(ds.kernel.values) == ["W3", "W2", "W1", "Werf"]
    assert ds.sizes["q"] == 401 and float(ds.q.max()) == 2.0
    for var in ds.data_vars:
        assert ds[var].attrs["units"] == "1" and ds[var].attrs["long_name"]
    compact = ds.sel(kernel=["W3", "W2", "W1"])
    assert np.all(np.isfinite(compact.W)) and np.all(compact.dWdr <= 0.0)
    werf0 = ds.W.sel(kernel="Werf", q=0.0)
    if dim == 1:
        assert float(werf0) == pytest.approx(1.0 / math.sqrt(math.pi), rel=1e-6)
    else:
        assert np.isnan(werf0)
        assert {"radial_weight", "radial_weight_gradient", "weighted_gradient"} <= set(ds.data_vars)
        # 4 pi r^2 W of Werf is the Gaussian 2/sqrt(pi) e^-q^2 (App. A.2).
        q = ds.q.values[1:]
        np.testing.assert_allclose(ds.radial_weight.sel(kernel="Werf").values[1:],
                                   2.0 / math.sqrt(math.pi) * np.exp(-q * q), rtol=1e-7)
        # d/dr(4 pi r^2 W) by the product rule equals a finite difference of 4 pi r^2 W.
        weight = ds.radial_weight.sel(kernel="W3").values
        fd = np.gradient(weight, ds.q.values)
        np.testing.assert_allclose(ds.radial_weight_gradient.sel(kernel="W3").values[1:-1],
                                   fd[1:-1], atol=2e-3)


def test_figure_files(written):
    outdir, files = written
    for stem in ("figA40", "figA41"):
        png = outdir / f"{stem}.png"
        assert png.stat().st_size > 10_000
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with xr.open_dataset(files["figA40.nc"]) as ds:
        assert {"W", "dWdr"} <= set(ds.data_vars) and ds.attrs["dimension"] == 1
    with xr.open_dataset(files["figA41.nc"]) as ds:
        assert {"W", "dWdr", "radial_weight", "radial_weight_gradient",
                "weighted_gradient"} <= set(ds.data_vars)
        assert list(ds.kernel.values) == ["W3", "W2", "W1", "Werf"]
        assert ds.W.dims == ("kernel", "q")
    assert not list(outdir.glob("*.tmp"))
