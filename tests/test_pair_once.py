"""Each pair once (``step_loops.forces_once``) against the gather form (``step_loops.forces``).

Both compute the same sums over the same pairs in a different order, so they agree to round-off:
the tolerance, 1e-12 of each output's largest value, is ~1e4 double-precision ulps, the
cancellation of sums of ~60-460 terms of both signs whose result is far smaller than its terms
(an acceleration from opposing pressures). The signal speed and the time-step length are a
maximum and a minimum of the same per-pair values: equal bit for bit.
"""
import numpy as np
import pytest

from lmcb.engine.scheme import Physics, Scheme

from conftest import make_particles

OUTPUTS = ("acc", "deint", "divv", "curlv", "drho", "xsph_dv", "shep")


def _cloud(n_side=9, seed=2, jitter=0.35):
    """A jittered lattice in the unit cube with a density contrast (variable h under ASPH) and a
    velocity field that compresses, shears and is random, so every term of the loop is nonzero."""
    rng = np.random.default_rng(seed)
    g = (np.arange(n_side) + 0.5) / n_side
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    pos += rng.uniform(-jitter, jitter, pos.shape) / n_side
    pos = 0.5 + (pos - 0.5) * (0.6 + 0.4 * np.linalg.norm(pos - 0.5, axis=1, keepdims=True))
    vel = -(pos - 0.5) + 0.3 * np.stack([-(pos[:, 1] - 0.5), pos[:, 0] - 0.5, 0 * pos[:, 0]], 1)
    vel += 0.1 * rng.normal(size=pos.shape)
    eint = 1.0 + 0.5 * rng.uniform(size=pos.shape[0])
    return pos, vel, eint


CASES = {
    "cubic-const-av": dict(kernel="cubic", dissipation="av", curl=True),
    "cubic-asph-balsara": dict(kernel="cubic", adaptive="asph", asph_n_p=40.0, dissipation="av_balsara", curl=True),
    "wendland-asph-mm-pairlength": dict(kernel="wendland_c2", adaptive="asph", asph_h_max=0.5, dissipation="av_mm",
                                        step_length="pair"),
    "erf-const-av-xsph": dict(kernel="erf", dissipation="av", xsph=True, curl=True),
    "erf-const-av-xsph-velocity": dict(kernel="erf", dissipation="av", xsph=True, xsph_continuity="velocity"),
    "erf-const-eos-damping": dict(kernel="erf", dissipation="eos_damping", gamma=1.1),
    "erf-const-av-refine": dict(kernel="erf", dissipation="av", refine=True, curl=True),
    "erf-const-av-refine-a39": dict(kernel="erf", dissipation="av", refine=True, refine_gradient="a39", curl=True),
    "erf-const-eos-damping-refine-xsph": dict(kernel="erf", dissipation="eos_damping", refine=True, xsph=True,
                                              gamma=1.01),
    "cubic-asph-av-refine": dict(kernel="cubic", adaptive="asph", dissipation="av", refine=True),
    "cubic-const-m97-periodic-a19": dict(kernel="cubic", dissipation="monaghan97", periodic=True, xsph=True,
                                         xsph_weights="a19"),
}


def _evaluated(case, pair_loop):
    kw = {**CASES[case], "pair_loop": pair_loop}
    ph = Physics(**kw)
    pos, vel, eint = _cloud()
    h = 0.06 if ph.kernel == "erf" else 0.16
    p = make_particles(ph, pos, vel=vel, h=h, eint=eint, mass=1.0 / pos.shape[0])
    scheme = Scheme(ph, capacity=p.capacity)
    scheme.derivatives(p)
    return ph, scheme, p


@pytest.mark.parametrize("case", sorted(CASES))
def test_pair_once_equals_the_gather_form(case):
    ph, _, once = _evaluated(case, "once")
    assert ph.pair_once
    _, _, gather = _evaluated(case, "gather")
    n = once.n
    assert np.median(once.nnb[:n]) > 30  # a real neighbourhood, not a sparse test
    for name in OUTPUTS:
        a, b = getattr(once, name)[:n], getattr(gather, name)[:n]
        if a.size == 0:
            continue
        scale = np.abs(b).max()
        assert scale > 0, name
        assert np.abs(a - b).max() <= 1e-12 * scale, (name, np.abs(a - b).max() / scale)
    assert np.array_equal(once.vsig[:n], gather.vsig[:n])
    assert np.array_equal(once.hdt[:n], gather.hdt[:n])
    if not ph.refine or ph.refine_sums:  # Newton's third law, pair by pair: the momentum change vanishes
        # (SPEC §5: not A.39's)
        total = (once.mass[:n, None] * once.acc[:n]).sum(0)
        assert np.abs(total).max() < 1e-12 * (once.mass[:n, None] * np.abs(once.acc[:n])).sum()


@pytest.mark.parametrize("case", ["cubic-const-m97-periodic-a19", "erf-const-av-xsph-velocity",
                                  "erf-const-av-refine"])
def test_pair_once_on_some_rows_writes_those_rows_as_the_full_evaluation(case):
    """Block steps evaluate some rows: each of them gets all its pairs (also those with rows not
    evaluated, which get nothing), the others keep what they held. (div v and curl v are inputs of
    the next evaluation's switches, and S_i of the conservative refinement's force on a neighbour,
    so they are left in place and compared, not blanked; XSPH's drift
    continuity reads the neighbours' correction, so the Werf case is the one with A.9 as written.)"""
    ph, scheme, p = _evaluated(case, "once")
    n = p.n
    full = {name: getattr(p, name)[:n].copy() for name in OUTPUTS + ("vsig", "hdt")}
    rows = np.sort(np.random.default_rng(4).choice(n, n // 3, replace=False)).astype(np.int64)
    others = np.setdiff1d(np.arange(n), rows)
    blanked = [name for name in full if name not in ("divv", "curlv", "shep")]
    for name in blanked:
        getattr(p, name)[:n] = np.nan
    scheme.rows = rows
    scheme.forces(p)
    for name, want in full.items():
        got = getattr(p, name)[:n]
        if got.size == 0:
            continue
        if name in blanked:
            assert np.isnan(got[others]).all(), name
        else:
            assert np.array_equal(got[others], want[others]), name
        scale = np.abs(want[rows]).max()
        assert np.abs(got[rows] - want[rows]).max() <= 1e-12 * scale, name


def test_pair_once_is_not_used_where_the_pair_terms_are_not_symmetric():
    assert Physics(kernel="erf", refine=True).pair_once  # its normalisation is per particle, at the end
    assert not Physics(adaptive="asph", asph_grad_h=True, pair_loop="once").pair_once
    assert not Physics(adaptive="asph", asph_symmetrisation="kernel_mean", pair_loop="once").pair_once
    assert not Physics(viscosity="constant", nu_shear=1e-3, pair_loop="once").pair_once
    assert Physics(pair_loop="once").pair_once and not Physics(kernel="erf", pair_loop="gather").pair_once
    # auto: once for a kernel whose profile calls exp (the gather loop does not vectorise), gather otherwise
    assert Physics(kernel="erf").pair_once and Physics(kernel="gauss").pair_once
    assert not Physics(kernel="cubic").pair_once and not Physics(kernel="wendland_c2").pair_once
    with pytest.raises(ValueError, match="pair_loop"):
        Physics(pair_loop="twice")


def test_constant_h_with_unequal_h_falls_back_to_the_gather_form():
    """Constant h uses h_ij = h_i, a pair that is not symmetric when the h differ: the scheme then
    gathers, so once and gather agree bit for bit."""
    out = {}
    for loop in ("once", "gather"):
        ph = Physics(kernel="cubic", pair_loop=loop)
        pos, vel, eint = _cloud()
        h = np.where(pos[:, 0] < 0.5, 0.14, 0.17)
        p = make_particles(ph, pos, vel=vel, h=h, eint=eint, mass=1.0 / pos.shape[0])
        Scheme(ph, capacity=p.capacity).derivatives(p)
        out[loop] = p.acc[: p.n].copy()
    assert np.array_equal(out["once"], out["gather"])


_THREADS = """
import sys, numba, numpy as np
sys.path.insert(0, "tests")
from test_pair_once import _evaluated
out = []
for threads in (1, 2):
    numba.set_num_threads(threads)
    _, _, p = _evaluated("erf-const-av-xsph", "once")
    out.append(np.concatenate([p.acc[: p.n].ravel(), p.deint[: p.n], p.xsph_dv[: p.n].ravel(), p.vsig[: p.n]]))
print(int(np.array_equal(out[0], out[1])))
"""


@pytest.mark.slow  # compiles the parallel build in a process of its own (~4 min)
def test_pair_once_gives_the_same_bits_on_one_and_two_threads(tmp_path):
    """The rows are summed in fixed slices (``ONCE_SLICES``), not per thread: a run resumed with another
    NUMBA_NUM_THREADS continues bit for bit."""
    import subprocess
    import sys
    from pathlib import Path

    env = {"NUMBA_CACHE_DIR": str(tmp_path / "cache"), "LMCB_SERIAL_JIT": "0", "NUMBA_NUM_THREADS": "2",
           "PATH": "/usr/bin:/bin"}
    res = subprocess.run([sys.executable, "-c", _THREADS], cwd=Path(__file__).resolve().parent.parent, env=env,
                         capture_output=True, text=True, timeout=1800)
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout.split()[-1] == "1"
