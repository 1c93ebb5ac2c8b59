"""Compile-time specialisation: each scene's effects give their own generated, cached module,
and an effect that is off is absent from it (SPEC §9, user demand 3)."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

from lmcb.engine.particles import Particles
from lmcb.engine.scheme import Physics, Scheme
from lmcb.engine.variants import load_variant, variant_dir

from conftest import ROOT


def _lattice_particles(n_side=8):
    g = (np.arange(n_side) + 0.5) / n_side
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    pos = np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])
    rng = np.random.default_rng(0)
    vel = rng.normal(scale=0.3, size=pos.shape)  # approaching pairs everywhere: AV is active
    p = Particles(pos.shape[0])
    p.add(pos, vel, 1.0 / pos.shape[0], 1.3 / n_side, 1.0, 1.0)
    p.vpred[: p.n] = p.vel[: p.n]
    p.epred[: p.n] = p.eint[: p.n]
    return p


def test_variants_differ_by_constants_and_are_files():
    on = Physics(dissipation="av").variant_constants()
    off = Physics(dissipation="none").variant_constants()
    mod_on = load_variant("lmcb.engine.step_loops", on)
    mod_off = load_variant("lmcb.engine.step_loops", off)
    assert mod_on is not mod_off
    assert mod_on.DISSIPATION == 1 and mod_off.DISSIPATION == 0
    assert mod_on.__file__.startswith(str(variant_dir()))
    assert load_variant("lmcb.engine.step_loops", dict(on)) is mod_on  # same key, same module


def test_dissipation_off_runs_no_av_code():
    """Counters compiled in only under COUNT_EFFECTS: the off variant never reaches the AV term."""
    counts = {}
    for diss in ("av", "none"):
        p = _lattice_particles()
        scheme = Scheme(Physics(dissipation=diss, count_effects=True), capacity=p.capacity)
        scheme.derivatives(p)
        counts[diss] = int(scheme.counters[: p.n, 0].sum())
    assert counts["av"] > 0
    assert counts["none"] == 0


_ZERO_VS_OFF = """
import sys
import numpy as np
sys.path.insert(0, "tests")
from test_variants import _lattice_particles
from lmcb.engine.scheme import Physics, Scheme
out = {}
for diss, alpha, beta in (("av", 0.0, 0.0), ("none", 1.0, 2.0)):
    p = _lattice_particles()
    Scheme(Physics(dissipation=diss, alpha=alpha, beta=beta), capacity=p.capacity).derivatives(p)
    order = np.argsort(p.ids[: p.n])
    out[diss] = np.concatenate([p.acc[: p.n][order].ravel(), p.deint[: p.n][order]])
print(int(np.array_equal(out["av"], out["none"])), float(np.abs(out["av"] - out["none"]).max()))
"""


def _build_mode() -> dict:
    """This process's jit build (``LMCB_SERIAL_JIT``, engine/jitopts.py), for a subprocess to share."""
    mode = os.environ.get("LMCB_SERIAL_JIT")
    return {} if mode is None else {"LMCB_SERIAL_JIT": mode}


def _evaluation():
    """One evaluation of a lattice (pressure forces, AV, signal speeds, density), sorted by id."""
    p = _lattice_particles()
    Scheme(Physics(dim=3), capacity=p.capacity).derivatives(p)
    order = np.argsort(p.ids[: p.n])
    return np.concatenate([p.acc[: p.n][order].ravel(), p.deint[: p.n][order], p.rho[: p.n][order],
                           p.vsig[: p.n][order], p.nnb[: p.n][order]])


def test_the_parallel_and_the_serial_build_compute_the_same(tmp_path):
    """``make test`` compiles the engine serially (LMCB_SERIAL_JIT=1: ~40 % less compile time); runs
    use the parallel build. The same evaluation in this process's build and, in a process of its
    own with its own cache (numba's does not key on the flag), in the other agrees to the last bits
    (fast-math lets each build vectorise its sums its own way: 1e-13 relative bounds a few
    roundings of sums of ~30 terms)."""
    from lmcb.engine.jitopts import PARALLEL

    other = "1" if PARALLEL else "0"
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache"), "LMCB_SERIAL_JIT": other, "PATH": "/usr/bin:/bin",
           "NUMBA_NUM_THREADS": "2"}
    code = ("import sys; import numpy as np; sys.path.insert(0, 'tests'); from test_variants import _evaluation; "
            "np.save(sys.argv[1], _evaluation())")
    out = tmp_path / "other.npy"
    res = subprocess.run([sys.executable, "-c", code, str(out)], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=900)
    assert res.returncode == 0, res.stderr[-2000:]
    theirs, ours = np.load(out), _evaluation()
    assert np.all(np.isfinite(ours)) and np.abs(ours).max() > 0
    np.testing.assert_allclose(theirs, ours, rtol=1e-13, atol=1e-13 * np.abs(ours).max())


def test_zero_coefficients_equal_the_off_variant_bit_for_bit(tmp_path):
    """alpha = beta = 0 with `av` gives exactly the accelerations and heating of `none`.

    Compiled IEEE-strict (LMCB_STRICT_FP=1, own cache): with fast-math the compiler may
    reassociate the two variants' sums differently, which moves the last bit (measured:
    <= 2e-15 relative) without any AV being computed.
    """
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "strict"), "LMCB_STRICT_FP": "1", "PATH": "/usr/bin:/bin",
           **_build_mode()}
    res = subprocess.run([sys.executable, "-c", _ZERO_VS_OFF], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    identical, diff = res.stdout.split()
    assert identical == "1", f"max difference {diff}"


def test_second_process_loads_the_variant_from_cache(tmp_path):
    """A fresh process compiles nothing for a variant already on disk (numba cache=True works)."""
    code = ("import time; t = time.perf_counter();"
            "import numpy as np; from lmcb.engine.scheme import Physics, Scheme;"
            "import sys; sys.path.insert(0, 'tests'); from test_variants import _lattice_particles;"
            "p = _lattice_particles(); Scheme(Physics(dim=3, kernel='wendland_c2'), capacity=p.capacity).derivatives(p);"
            "print(time.perf_counter() - t)")
    cache = tmp_path / "cache"
    warm = os.environ.get("NUMBA_CACHE_DIR")
    if warm and Path(warm).is_dir():
        # The engine's other functions from the suite's cache (they are not what is tested, and
        # compiling them cold took ~60 s); every variant removed, so the first process compiles its own.
        try:
            shutil.copytree(warm, cache, ignore=lambda d, names: [x for x in names if x.startswith("lmcb_variants")])
        except shutil.Error:
            pass  # a file another test process was replacing: it is compiled afresh instead
    env = {"NUMBA_CACHE_DIR": str(cache), "PATH": "/usr/bin:/bin", **_build_mode()}  # that of the copied cache
    first = float(subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                                 check=True).stdout)
    second = float(subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                                  check=True).stdout)
    # Compiling the step costs seconds; loading it from the cache a fraction of that.
    assert second < 0.5 * first, (first, second)


def test_the_neighbour_variant_is_a_whole_copy_of_the_package():
    """The ``PAIR_H_MAX`` variant of the package ``lmcb.engine.neighbours`` copies every module of it, and
    they import one another (relatively): no part of the variant calls the default's pair tests."""
    import lmcb.engine.neighbours as default

    nbv = load_variant("lmcb.engine.neighbours", {"PAIR_H_MAX": True})
    assert nbv.__file__.startswith(str(variant_dir())) and nbv.PAIR_H_MAX and not default.PAIR_H_MAX
    modules = sorted(p.stem for p in Path(default.__file__).parent.glob("*.py") if p.stem != "__init__")
    assert {"pairs", "gather", "filtering", "skin", "reference", "neighbour_list"} <= set(modules)
    for name in modules:
        module = getattr(nbv, name)
        assert module.__name__ == f"{nbv.__name__}.{name}"
        assert getattr(module, "PAIR_H_MAX", True), name
        for value in vars(module).values():
            owner = getattr(getattr(value, "py_func", value), "__module__", None) or ""
            assert not owner.startswith("lmcb.engine.neighbours"), (name, value)
    assert nbv.NeighbourList is nbv.neighbour_list.NeighbourList and nbv.NeighbourList is not default.NeighbourList
