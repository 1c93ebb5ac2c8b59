"""Kernel products of the paper's App. A.2: Table A.1 and Figs. A.40/A.41.

* :func:`table_a1` regenerates Table A.1, the 1D quadrature error
  E = 1 - h^-1 sum_j W(|x_j|) dx_j of the kernels W3 (A.22), W2 (A.24), W1 (A.23) and
  Werf (A.26) on a uniform grid x_j = j dx, beside the paper's printed values.
* :func:`kernel_profiles` tabulates W and dW/dr of the same kernels in 1D (Fig. A.40) and
  in 3D (Fig. A.41, which also shows the profiles multiplied by 4 pi r^2 h^-2).
* :func:`write_table_a1` and :func:`write_kernel_figures` write the products atomically.

All kernels come from the engine registry (:mod:`lmcb.engine.kernels`), so the products show
the kernels the engine integrates with, not a re-implementation. Throughout h = 1, so r = q
and every tabulated quantity is in units of the matching power of h (stored as units "1").

References
----------
Lanzafame (2024), New Astronomy 105, 102099, App. A.2, Table A.1, Figs. A.40–A.41,
Eqs. A.22–A.26, A.32–A.33.
"""
from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from lmcb.engine.kernels import get_kernel

#: Grid spacings dx/h of the rows of Table A.1 (0.0333... is printed as 0.0\bar{3}).
TABLE_A1_SPACINGS = (0.5, 0.2, 0.1, 0.05, 1.0 / 30.0, 0.025, 0.01)

#: Columns of Table A.1: label -> (registry kernel, window |x|/h, paper equation).
TABLE_A1_COLUMNS = {
    "W3": ("cubic", 2.0, "A.22"),
    "W2": ("fulk_quinn", 2.0, "A.24"),
    "W1": ("wendland_c2", 1.0, "A.23"),
    "Werf_2h": ("erf", 2.0, "A.26"),
    "Werf_4h": ("erf", 4.0, "A.26"),
}

#: Table A.1 as printed in the paper, one tuple per column in the order of TABLE_A1_SPACINGS.
PAPER_TABLE_A1 = {
    "W3": (0.0, 0.0, 1.7881393e-7, -1.1920929e-7, 1.1920929e-7, 1.7881393e-7, 2.3841858e-7),
    "W2": (-9.7656250e-4, -2.4914742e-5, -1.5497208e-6, -1.1920929e-7, 1.1920929e-7, 0.0, 0.0),
    "W1": (-1.5625000e-2, -4.0006638e-4, -2.4914742e-5, -1.5497208e-6, -1.1920929e-7,
           -1.1920929e-7, 0.0),
    "Werf_2h": (1.1616349e-3, 2.8848052e-3, 3.7131906e-3, 4.1782260e-3, 4.3407679e-3,
                4.4238567e-3, 4.4740438e-3),
    "Werf_4h": (1.1920929e-7, 5.9604645e-8, 5.9604645e-8, 0.0, 0.0, 4.1723251e-7, 5.9604645e-7),
}

#: Resolution of a single-precision number just below 1 (2^-24): the grain of the paper's
#: E = 1 - S when S ~ 1 is summed in float32. Every printed entry is a multiple of it.
FLOAT32_GRAIN = 2.0**-24
#: Paper entries up to this size are float32 round-off, not a quadrature error, and are not
#: compared (16 grains ~ 9.5e-7: the largest such entry, Werf 4h at dx = 0.01, is 10 grains,
#: accumulated over 801 terms; the next larger entries, 26 grains, are compared).
FLOAT32_NOISE = 16 * FLOAT32_GRAIN

#: Kernels of Figs. A.40/A.41: label -> registry name, in the paper's legend order.
FIGURE_KERNELS = {"W3": "cubic", "W2": "fulk_quinn", "W1": "wendland_c2", "Werf": "erf"}


# --- Table A.1 --------------------------------------------------------------------------
def grid_offsets(dx: float, window: float) -> np.ndarray:
    """Offsets x_j = j dx, j = -J..J, with J dx = ``window`` (end points included).

    J is rounded, not floored, so that e.g. 1/30 or 0.1 (not exact binary fractions) still
    reach the window edge instead of stopping one point short.
    """
    n_side = int(round(window / dx))
    if not math.isclose(n_side * dx, window, rel_tol=1e-9):
        raise ValueError(f"spacing {dx!r} does not divide the window {window!r}")
    return np.arange(-n_side, n_side + 1) * dx


def summation_error(kernel: str, dx: float, window: float) -> float:
    """E = 1 - sum_j W(|x_j|) dx over |x_j| <= window, h = 1, in float64 (Table A.1).

    The sum is two-sided (W of A.22–A.26 is normalised over the whole line), and the end
    points |x_j| = window are kept: they add 0 for the compact kernels, and for Werf they
    are where the window, not the kernel, cuts (at 4h the engine profile is already zero
    there since it is cut at q < 4).
    """
    x = grid_offsets(dx, window)
    weights = get_kernel(kernel).w(np.abs(x), 1.0, 1)
    return float(1.0 - math.fsum(weights * dx))


def summation_error_float32(kernel: str, dx: float, window: float) -> float:
    """E of :func:`summation_error` accumulated in single precision.

    Emulates a float32 code: the self term plus twice each one-sided term, summed from the
    centre outwards, then 1 - S. It is one plausible order among many; it shows the size
    and the 2^-24 granularity of the paper's round-off, not its exact digits.
    """
    x = grid_offsets(dx, window)
    n_side = (x.size - 1) // 2
    w = get_kernel(kernel).w(np.abs(x[n_side:]), 1.0, 1).astype(np.float32)
    dx32, two = np.float32(dx), np.float32(2.0)
    total = np.float32(w[0] * dx32)
    for value in w[1:]:
        total = np.float32(total + np.float32(two * value * dx32))
    return float(np.float32(1.0) - total)


def werf_2h_asymptote(dx: float) -> float:
    """Small-dx form of the Werf 0 <= x <= 2h entry: erfc(2) - dx W(2) + (2/3) dx^2 W(2).

    The window truncation loses erfc(2) (A.28); keeping the end points with full (not
    trapezoidal half) weight adds dx W(2) back, and the Euler–Maclaurin term of the
    trapezoidal rule, -(dx^2/12) [W'(2) - W'(-2)] = (2/3) dx^2 W(2), takes a little off
    again (W(2) = e^-4/sqrt(pi) in 1D, W'(x) = -2x W). The next term is O(dx^4).
    """
    w2 = math.exp(-4.0) / math.sqrt(math.pi)
    return math.erfc(2.0) - dx * w2 + (2.0 / 3.0) * dx * dx * w2


def werf_2h_spacing(value: float) -> float:
    """The spacing dx whose Werf 2h entry is ``value``, inverting :func:`werf_2h_asymptote`."""
    w2 = math.exp(-4.0) / math.sqrt(math.pi)
    a, b, c = (2.0 / 3.0) * w2, -w2, math.erfc(2.0) - value
    return (-b - math.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)


def euler_maclaurin_error(label: str, dx: float) -> float:
    """Exact E of the compact 1D kernels for 1/dx integer (h = 1), Table A.1 columns W3/W2/W1.

    The Euler–Maclaurin remainder of the (end-point-free) sum is set by the jumps of the odd
    derivatives of W. For W3 the jumps of W''' cancel, so E = 0; for W1, (5/4)(1-q)^3(1+3q),
    the only term is -(B_4/4!) dx^4 C sum[W'''] = dx^4/4, so E = -dx^4/4; W2 is W1 stretched
    by two, so E = -(dx/2)^4/4 = -dx^4/64.
    """
    return {"W3": 0.0, "W2": -dx**4 / 64.0, "W1": -dx**4 / 4.0}[label]


def agree_to_digits(ours: float, paper: float, digits: int = 4) -> bool:
    """Whether ``ours`` equals ``paper`` to ``digits`` significant digits of ``paper``.

    Half a unit of the last kept digit of the printed value is the tolerance.
    """
    if paper == 0.0:
        return ours == 0.0
    unit = 10.0 ** (math.floor(math.log10(abs(paper))) - digits + 1)
    return abs(ours - paper) <= 0.5 * unit


def _paper_value(label: str, dx: float) -> float:
    for spacing, value in zip(TABLE_A1_SPACINGS, PAPER_TABLE_A1[label]):
        if math.isclose(spacing, dx, rel_tol=1e-9):
            return value
    return math.nan


def _paper_spacing(label: str, dx: float) -> float:
    # The Werf 2h value printed in the 0.01 row is the dx = 0.02 sum (note (b)).
    if label == "Werf_2h" and math.isclose(dx, 0.01, rel_tol=1e-9):
        return 0.02
    return dx


def table_a1(spacings=TABLE_A1_SPACINGS) -> pd.DataFrame:
    """Regenerate the paper's Table A.1 (1D summation error of the kernels A.22–A.26).

    Parameters
    ----------
    spacings : sequence of float
        Grid spacings dx/h (h = 1). Each must divide every window (1h, 2h, 4h).

    Returns
    -------
    pandas.DataFrame
        Index ``dx_over_h``. For each column label of :data:`TABLE_A1_COLUMNS` (``W3``,
        ``W2``, ``W1``, ``Werf_2h``, ``Werf_4h``):

        ``<label>``
            E = 1 - sum_j W(|x_j|) dx in float64.
        ``<label>_float32``
            the same sum in single precision (:func:`summation_error_float32`).
        ``<label>_paper``
            the paper's printed entry (NaN for spacings not in the paper).
        ``<label>_rel_diff``
            (ours - paper)/|paper| where the paper's entry is above float32 round-off
            (:data:`FLOAT32_NOISE`), NaN otherwise. For ``Werf_2h`` at the 0.01 row "ours"
            is the dx = 0.02 sum, which the printed value belongs to (note (b)).

        ``df.attrs["notes"]`` holds the notes (a)–(d) as a list of str, with the numbers
        computed here; ``df.attrs["columns"]`` describes each label.
    """
    spacings = tuple(float(s) for s in spacings)
    data = {}
    for label, (kernel, window, _eq) in TABLE_A1_COLUMNS.items():
        ours = [summation_error(kernel, dx, window) for dx in spacings]
        paper = [_paper_value(label, dx) for dx in spacings]
        compared = [summation_error(kernel, _paper_spacing(label, dx), window) for dx in spacings]
        data[label] = ours
        data[f"{label}_float32"] = [summation_error_float32(kernel, dx, window) for dx in spacings]
        data[f"{label}_paper"] = paper
        data[f"{label}_rel_diff"] = [
            (c - p) / abs(p) if abs(p) > FLOAT32_NOISE else math.nan for c, p in zip(compared, paper)
        ]
    df = pd.DataFrame(data, index=pd.Index(spacings, name="dx_over_h"))
    df.attrs["columns"] = {
        label: f"{get_kernel(kernel).name} ({eq}), 0 <= |x_j|/h <= {window:g}"
        for label, (kernel, window, eq) in TABLE_A1_COLUMNS.items()
    }
    df.attrs["notes"] = table_a1_notes(df)
    return df


def table_a1_notes(df: pd.DataFrame) -> list[str]:
    """Notes (a)–(d) on the comparison with the printed Table A.1, numbers computed here."""
    grains = _float32_grains(df)
    werf_002 = summation_error("erf", 0.02, 2.0)
    werf_001 = summation_error("erf", 0.01, 2.0)
    printed = PAPER_TABLE_A1["Werf_2h"][-1]
    dx_fit = werf_2h_spacing(printed)
    return [
        "(a) Float32 round-off. Every printed entry is an integer multiple of 2^-24 = "
        f"{FLOAT32_GRAIN:.7e} (e.g. 1.1920929e-7 = 2^-23), the grain of 1 - S for a sum S ~ 1 "
        "accumulated in single precision. Entries of that order (|E| <= 16 x 2^-24 = "
        f"{FLOAT32_NOISE:.2e}) are round-off and are not compared. Our float64 values are the "
        "exact quadrature errors: W3 gives |E| <= 1e-15 (the jumps of W3''' cancel, so the "
        "Euler-Maclaurin remainder vanishes), W1 gives -dx^4/4 and W2 -dx^4/64 (e.g. "
        f"W1 at 0.01: {euler_maclaurin_error('W1', 0.01):.2e}), below the float32 noise level for "
        "W1 at dx <= 1/30 and W2 at dx <= 0.05. A float32 emulation of the sum (column *_float32) lands within "
        f"{grains:.0f} grains of every printed entry. For the same reason the entries just "
        "above round-off carry a few grains of error: W2 at 0.2 and W1 at 0.1 print "
        "-2.4914742e-5 (418 grains) against the exact -2.5e-5, W2 at 0.1 and W1 at 0.05 print "
        "-1.5497208e-6 against -1.5625e-6, W1 at 0.2 prints -4.0006638e-4 against -4.0e-4; "
        "they agree to 2-3 significant digits, not 4.",
        "(b) The Werf 0 <= x <= 2h entry printed in the dx/h = 0.01 row, 4.4740438e-3, is the "
        f"dx/h = 0.02 sum: we get {werf_002:.7e} at 0.02 (relative difference "
        f"{(werf_002 - printed) / printed:+.1e}) but {werf_001:.7e} at 0.01 "
        f"({(werf_001 - printed) / printed:+.1e}). Inverting the small-dx form "
        f"E ~ erfc(2) - dx W(2) + (2/3) dx^2 W(2), W(2) = e^-4/sqrt(pi), for the printed value "
        f"gives dx = {dx_fit:.4f}. The "
        "*_rel_diff of that row is taken against the 0.02 sum.",
        "(c) Truncation loss. The 4h window of the untruncated Gaussian loses "
        f"erfc(4) = {math.erfc(4.0):.4e} of the weight (the engine's Werf, cut at q < 4, loses "
        f"{werf_truncation_loss(1):.4e} in 1D, so its 4h column tends to that loss plus "
        "dx e^-16/sqrt(pi) from the excluded end points); the paper's printed erfc(4) ~ 2.769e-9 "
        "(A.33) is a slip: the four-term series A.32 itself gives "
        f"{_erfc_asymptotic(4.0, 4):.4e}. Likewise erfc(2) = {math.erfc(2.0):.4e}, not the "
        f"printed 4.744e-3 (four-term series: {_erfc_asymptotic(2.0, 4):.4e}). As dx -> 0 the "
        "Werf 2h column tends to erfc(2) - dx W(2) + (2/3) dx^2 W(2) (end points at full weight).",
        "(d) Setup: h = 1, x_j = j dx for j = -J..J with J = round(window/dx), end points "
        "included, two-sided sum of the engine's normalised 1D kernels (lmcb.engine.kernels), "
        "accumulated in float64 with math.fsum.",
    ]


def werf_truncation_loss(dim: int) -> float:
    """1 - integral of the engine's Werf over r <= 4h in ``dim`` dimensions (erfc(4) if exact).

    Integrated by quadrature of the registry kernel itself, so the number reflects how the
    engine normalises Werf (A.26 is normalised over the whole space, Eq. A.31).
    """
    from scipy.integrate import quad

    kernel = get_kernel("erf")
    surface = {1: 2.0, 2: 2.0 * math.pi, 3: 4.0 * math.pi}[dim]
    inside, _ = quad(lambda r: surface * r ** (dim - 1) * float(kernel.w(r, 1.0, dim)),
                     0.0, kernel.support, epsabs=1e-15, epsrel=1e-13, limit=200)
    return 1.0 - inside


def _float32_grains(df: pd.DataFrame) -> float:
    """Largest |paper - float32 emulation| over the table, in units of 2^-24."""
    worst = 0.0
    for label, (kernel, window, _eq) in TABLE_A1_COLUMNS.items():
        for dx, paper in zip(df.index, df[f"{label}_paper"]):
            if not math.isnan(paper):
                ours = summation_error_float32(kernel, _paper_spacing(label, dx), window)
                worst = max(worst, abs(ours - paper) / FLOAT32_GRAIN)
    return worst


def _erfc_asymptotic(z: float, n_terms: int) -> float:
    """Asymptotic series A.32 of erfc(z) kept to ``n_terms`` terms (1 plus n_terms - 1 sums)."""
    series = sum((-1) ** n * math.factorial(2 * n) / (math.factorial(n) * (2 * z) ** (2 * n))
                 for n in range(n_terms))
    return math.exp(-z * z) / (z * math.sqrt(math.pi)) * series


def table_a1_markdown(df: pd.DataFrame) -> str:
    """Table A.1 as Markdown (one line per column and spacing), with the notes under it."""
    lines = [
        "# Table A.1: 1D summation error E = 1 - sum_j W(|x_j|) dx (h = 1)",
        "",
        "| column | window | dx/h | E (float64) | E (float32 sum) | paper | rel. diff |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, (_kernel, window, eq) in TABLE_A1_COLUMNS.items():
        for dx, row in df.iterrows():
            rel = row[f"{label}_rel_diff"]
            paper = row[f"{label}_paper"]
            lines.append(
                f"| {label} ({eq}) | 0 <= x/h <= {window:g} | {dx:.4g} | {row[label]:.7e} "
                f"| {row[f'{label}_float32']:.7e} | {'' if math.isnan(paper) else f'{paper:.7e}'} "
                f"| {'' if math.isnan(rel) else f'{rel:+.2e}'} |"
            )
    lines += ["", "## Notes", ""]
    lines += [f"- {note}" for note in df.attrs.get("notes", [])]
    return "\n".join(lines) + "\n"


def write_table_a1(outdir) -> dict[str, Path]:
    """Write ``table_A1.csv`` and ``table_A1.md`` into ``outdir`` atomically.

    Returns
    -------
    dict
        ``{"csv": path, "md": path}``.
    """
    outdir = Path(outdir)
    df = table_a1()
    csv_path, md_path = outdir / "table_A1.csv", outdir / "table_A1.md"
    _atomic_write(csv_path, lambda tmp: df.to_csv(tmp, float_format="%.10e"))
    _atomic_write(md_path, lambda tmp: Path(tmp).write_text(table_a1_markdown(df)))
    return {"csv": csv_path, "md": md_path}


# --- Figs. A.40 and A.41 ----------------------------------------------------------------
def _profile(kernel, dim: int, q: np.ndarray):
    """W and dW/dr at h = 1; NaN at q = 0 where the kernel has no finite value (Werf 2D/3D)."""
    w = np.full(q.shape, np.nan)
    dw = np.full(q.shape, np.nan)
    # Werf's 1D profile is finite at 0; only its 2D/3D forms (1/q, 1/q^2) diverge.
    ok = (q > 0.0) | kernel.finite_self_term | (dim == 1)
    w[ok] = kernel.w(q[ok], 1.0, dim)
    dw[ok] = kernel.dwdr(q[ok], 1.0, dim)
    return w, dw


def kernel_profiles(dim: int, q=None) -> xr.Dataset:
    """Radial profiles of W3, W2, W1 and Werf (Eqs. A.22–A.26) for Figs. A.40 (1D) and A.41 (3D).

    Parameters
    ----------
    dim : {1, 3}
        Dimension: 1 for Fig. A.40, 3 for Fig. A.41 (2 is accepted too).
    q : array_like, optional
        q = r/h with h = 1; default ``np.linspace(0, 2, 401)`` (the paper plots Werf up to
        q = 2 "for a restricted comparison").

    Returns
    -------
    xarray.Dataset
        Dimensions ``kernel`` (W3, W2, W1, Werf) x ``q``; coordinates ``registry_name`` and
        ``equation`` per kernel. Variables ``W`` and ``dWdr``; for dim = 3 also
        ``radial_weight`` = 4 pi q^2 W (4 pi r^2 h^-2 W of Fig. A.41), ``radial_weight_gradient``
        = d/dr (4 pi r^2 W) and ``weighted_gradient`` = 4 pi r^2 h^-2 dW/dr (the paper's
        "-grad W 4 pi r^2" of the lower-right panel of Fig. A.41). Werf has NaN at q = 0 in 3D.
    """
    q = np.linspace(0.0, 2.0, 401) if q is None else np.asarray(q, dtype=float)
    labels = list(FIGURE_KERNELS)
    kernels = [get_kernel(FIGURE_KERNELS[label]) for label in labels]
    profiles = [_profile(k, dim, q) for k in kernels]
    w = np.array([p[0] for p in profiles])
    dw = np.array([p[1] for p in profiles])
    dims = ("kernel", "q")
    ds = xr.Dataset(
        {
            "W": (dims, w, {"long_name": f"{dim}D kernel W(r, h) h^{dim}", "units": "1"}),
            "dWdr": (dims, dw, {"long_name": f"{dim}D kernel gradient dW/dr h^{dim + 1}",
                                "units": "1"}),
        },
        coords={
            "kernel": ("kernel", labels, {"long_name": "kernel label of the paper"}),
            "q": ("q", q, {"long_name": "q = r/h", "units": "1"}),
            "registry_name": ("kernel", [k.name for k in kernels],
                              {"long_name": "lmcb.engine.kernels registry name"}),
            "equation": ("kernel", [k.equation for k in kernels],
                         {"long_name": "paper equation"}),
        },
        attrs={
            "title": f"Radial kernel profiles in {dim}D (Lanzafame 2024, Fig. "
                     f"{'A.40' if dim == 1 else 'A.41'})",
            "dimension": dim,
            "h": 1.0,
            "Conventions": "CF-1.8",
            "source": "lmcb.analysis.kernel_products.kernel_profiles (lmcb.engine.kernels registry)",
        },
    )
    if dim == 3:
        ds = ds.assign(_radial_weights(q, w, dw))
    return ds


def _radial_weights(q: np.ndarray, w: np.ndarray, dw: np.ndarray) -> dict:
    """4 pi r^2 W, its r-derivative and 4 pi r^2 dW/dr (h = 1), the weights of Fig. A.41.

    In 3D the effective interpolation weight is 4 pi r^2 W, not W (App. A.2), which is
    what the right-hand panels of Fig. A.41 show.
    """
    dims = ("kernel", "q")
    surface = 4.0 * np.pi * q**2
    return {
        "radial_weight": (dims, surface * w, {
            "long_name": "radial weight 4 pi r^2 h^-2 W h^3", "units": "1"}),
        "radial_weight_gradient": (dims, 8.0 * np.pi * q * w + surface * dw, {
            "long_name": "d/dr (4 pi r^2 W) h^2", "units": "1"}),
        "weighted_gradient": (dims, surface * dw, {
            "long_name": "4 pi r^2 h^-2 dW/dr h^4", "units": "1"}),
    }


def _legend_label(ds: xr.Dataset, i: int) -> str:
    return f"{ds.kernel.values[i]} ({ds.registry_name.values[i]}, Eq. {ds.equation.values[i]})"


def _plot_panels(ds: xr.Dataset, panels, ncols: int, title: str):
    """One figure with one panel per (variable, y label), all kernels on each, x = q."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nrows = math.ceil(len(panels) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(5.0 * ncols, 3.8 * nrows), squeeze=False)
    for ax, (var, ylabel) in zip(axes.flat, panels):
        for i in range(ds.sizes["kernel"]):
            ax.plot(ds.q, ds[var].isel(kernel=i), label=_legend_label(ds, i))
        ax.axhline(0.0, color="0.6", lw=0.5)
        ax.set_xlabel("q = r/h")
        ax.set_ylabel(ylabel)
        ax.set_xlim(float(ds.q.min()), float(ds.q.max()))
    _clip_divergent(axes.flat, ds, panels)
    axes.flat[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig, plt


def _clip_divergent(axes, ds: xr.Dataset, panels) -> None:
    # Werf diverges at q -> 0 in 3D; scale each panel to the compact kernels (with a margin)
    # so that the divergence does not flatten the other curves.
    compact = [i for i, name in enumerate(ds.registry_name.values) if get_kernel(name).finite_self_term]
    for ax, (var, _label) in zip(axes, panels):
        values = ds[var].isel(kernel=compact).values
        lo, hi = np.nanmin(values), np.nanmax(values)
        span = hi - lo
        # Generous margin on the side the curves extend to, a sliver on the other.
        ax.set_ylim(lo - (0.25 if lo < 0.0 else 0.05) * span, hi + (0.25 if hi > 0.0 else 0.05) * span)


def write_kernel_figures(outdir) -> dict[str, Path]:
    """Write Figs. A.40 (1D) and A.41 (3D) as PNG and their data as netCDF, atomically.

    Files: ``figA40.png``, ``figA40.nc`` (1D W and dW/dr) and ``figA41.png``, ``figA41.nc``
    (3D W, dW/dr, 4 pi r^2 h^-2 W and 4 pi r^2 h^-2 dW/dr). The netCDF files also carry
    ``radial_weight_gradient`` = d/dr(4 pi r^2 W).

    Returns
    -------
    dict
        File label (``figA40.png`` ...) -> path.
    """
    outdir = Path(outdir)
    written = {}
    products = {
        "figA40": (kernel_profiles(1), [("W", "W h"), ("dWdr", "dW/dr h^2")], 2,
                   "Fig. A.40: 1D kernels and radial gradients"),
        "figA41": (kernel_profiles(3), [
            ("W", "W h^3"), ("dWdr", "dW/dr h^4"),
            ("radial_weight", "4 pi r^2 h^-2 W h^3"),
            ("weighted_gradient", "4 pi r^2 h^-2 dW/dr h^4"),
        ], 2, "Fig. A.41: 3D kernels, gradients, and both times 4 pi r^2 h^-2"),
    }
    for stem, (ds, panels, ncols, title) in products.items():
        fig, plt = _plot_panels(ds, panels, ncols, title)
        png, nc = outdir / f"{stem}.png", outdir / f"{stem}.nc"
        try:
            _atomic_write(png, lambda tmp: fig.savefig(tmp, format="png", dpi=120))
        finally:
            plt.close(fig)
        _atomic_write(nc, lambda tmp: ds.to_netcdf(tmp, engine="netcdf4"))
        written[png.name], written[nc.name] = png, nc
    return written


# --- helpers ----------------------------------------------------------------------------
def _atomic_write(path: Path, write) -> None:
    """Call ``write(tmp)`` on a temp file beside ``path``, then move it over ``path``.

    The temp file sits in the same directory so that :func:`os.replace` is an atomic rename;
    readers see either the old file or the complete new one.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
