"""ASPH's kernel average (C.8) and conservative grad-h form (C.11-C.13) against known answers.

- C.8 (``physics.asph.symmetrisation: kernel_mean``): the pair forces stay antisymmetric with
  strongly varying h (momentum to round-off in a Plummer density gradient), and with one h for
  all particles the kernel average is the kernel of the mean h, so the forces equal C.7's.
- grad-h (``physics.asph.grad_h: true``): after the h-rho solve every particle satisfies
  h_i = eta (m_i/rho_i)^(1/d) to the iteration's tolerance (1e-6, ``physics.asph.tol``), with rho_i
  summed independently by brute force; Omega_i = 1 on a uniform lattice up to the lattice's own
  error; momentum is conserved to round-off; an adiabatic expansion keeps each particle's entropy
  p/rho^gamma to the leapfrog's second order (the non-conservative ASPH does not, at any step);
  total energy is conserved to second order by both forms (the engine evolves eps with pairwise
  terms: docs/physics.md); a Sod tube is as accurate as with the plain ASPH.
- Both need pairs within support * max(h_i, h_j): the neighbour variant matches brute force
  while particles move and h changes, with the skin reused.
"""
import numpy as np
import pytest

import lmcb.engine.kernels as kmod
import lmcb.engine.neighbours as nbdef
from lmcb.analysis.verification import sod_errors
from lmcb.caseid import case_id
from lmcb.engine.ics import blob
from lmcb.engine.kernels import get_kernel
from lmcb.engine.particles import Particles
from lmcb.engine.physics.smoothing import asph_eta
from lmcb.engine.run import run_scene
from lmcb.engine.scene import SceneError, dump, validate
from lmcb.engine.scheme import Physics, Scheme
from lmcb.engine.simulation import Simulation
from lmcb.engine.snapshots import list_snapshots
from lmcb.engine.variants import load_variant

from conftest import SCENES
from conftest import make_particles as _particles

TOL = 1e-6  # physics.asph.tol, the default


def _lattice(n_side, box=1.0, centred=True):
    g = (np.arange(n_side) + 0.5) / n_side * box - (0.5 * box if centred else 0.0)
    X, Y, Z = np.meshgrid(g, g, g, indexing="ij")
    return np.column_stack([X.ravel(), Y.ravel(), Z.ravel()])


def _plummer(n_side=24, seed=8):
    """A jittered lattice stretched radially to the Plummer mass profile (a = 1): h varies ~10x."""
    rng = np.random.default_rng(seed)
    g = _lattice(n_side, box=2.0)
    g += rng.uniform(-0.2, 0.2, g.shape) * (2.0 / n_side)
    r = np.linalg.norm(g, axis=1)
    keep = (r < 0.9) & (r > 0)
    g, r = g[keep], r[keep]
    pos = g * (1.0 / np.sqrt(1.0 - r**2))[:, None]
    # Its density for unit total mass (the truncation at r = 0.9 keeps 0.729 of the Plummer mass).
    rho = 3.0 / (4.0 * np.pi * 0.9**3) * (1.0 + np.sum(pos**2, axis=1)) ** -2.5
    return pos, rho


def _evaluate(physics, p, times=1):
    sc = Scheme(physics, capacity=p.capacity)
    for _ in range(times):
        sc.derivatives(p)
    return sc


def _brute_density(p, rows, dim=3, kernel="cubic"):
    """rho_i = sum_j m_j W(r_ij, h_i) over every particle (self included), for the given rows."""
    k = get_kernel(kernel)
    f, _ = k.profiles[dim]
    fvec = np.vectorize(getattr(kmod, f))
    n = p.n
    out = np.empty(len(rows))
    for a, i in enumerate(rows):
        q = np.linalg.norm(p.pos[:n] - p.pos[i], axis=1) / p.h[i]
        out[a] = k.norm(dim) * np.sum(p.mass[:n] * fvec(q)) / p.h[i] ** dim
    return out


# -- the neighbour variant ------------------------------------------------------------------------
@pytest.mark.slow  # 68 s in CI (cold cache); the variant's lists are also checked across skins by test_max_h_lists_with_a_skin_change_nothing
def test_max_h_neighbour_variant_matches_brute_force_while_h_changes():
    """Pairs |r_ij| < 2 max(h_i, h_j), h varying by ±30 % per particle and oscillating by ±15 % in
    time, particles drifting: the filtered list equals brute force at every step with the skin reused
    (the bound of ``skin_used`` with the full support on the growth of h)."""
    nbv = load_variant("lmcb.engine.neighbours", {"PAIR_H_MAX": True})
    rng = np.random.default_rng(5)
    n = 700
    pos = rng.random((n, 3))
    vel = 0.5 * rng.normal(size=(n, 3)) * rng.uniform(0.2, 1.0, (n, 1))
    h0 = 0.11 * np.exp(rng.uniform(-0.3, 0.3, n))
    phase = rng.uniform(0, 2 * np.pi, n)
    ids = np.arange(n)
    state = {"pos": pos, "vel": vel, "h0": h0, "phase": phase, "ids": ids}
    h = h0.copy()

    def permute(order):
        for arr in list(state.values()) + [h]:
            arr[:] = arr[order]

    nl = nbv.NeighbourList(3, 2.0, n, False, np.zeros(3), np.ones(3), skin=0.4)
    default_pairs = []
    t = 0.0
    for _ in range(60):
        t += 0.002
        pos += 0.002 * vel
        h[:] = h0 * (1.0 + 0.15 * np.sin(40.0 * t + phase))
        nbr, nnb = nl.update(pos, h, n, permute)
        exact = {(int(ids[i]), int(ids[nbr[i, k]])) for i in range(n) for k in range(nnb[i])}
        ref = {(int(ids[i]), int(ids[j])) for i, j in nbv.brute_force_pairs(pos, h, n, 2.0, False, np.zeros(3))}
        assert exact == ref
        default_pairs.append(len(ref))
    assert nl.rebuilds < 60 / 4, nl.rebuilds  # the skin list was reused
    # The criterion is the wider one: more pairs than support * h_ij gives.
    assert len(nbdef.brute_force_pairs(pos, h, n, 2.0, False, np.zeros(3))) < default_pairs[-1]


# -- C.8 ------------------------------------------------------------------------------------------
@pytest.mark.slow  # ~100 s in CI (2 workers, cold cache); C.8's loops run in CI through test_kernel_mean_equals_h_mean_for_equal_h
def test_kernel_mean_conserves_momentum_with_strongly_varying_h():
    """Plummer gradient (h from 0.09 to the cap 0.3), random velocities, AV on: sum_i m_i a_i vanishes to
    round-off of sum_i m_i |a_i| and sum_i m_i (v_i . a_i + deps_i/dt) of its magnitude (the pair terms
    are antisymmetric whatever h_i / h_j)."""
    pos, rho = _plummer()
    n = pos.shape[0]
    rng = np.random.default_rng(3)
    ph = Physics(adaptive="asph", asph_symmetrisation="kernel_mean", dissipation="av", asph_h_max=0.3)
    p = _particles(ph, pos, vel=rng.normal(0, 0.3, (n, 3)), h=0.1, rho=rho, mass=1.0 / n, eint=0.5)
    _evaluate(ph, p, times=3)
    h = p.h[:n]
    assert h.max() / h.min() > 3.0
    m = p.mass[:n]
    force = m[:, None] * p.acc[:n]
    assert np.abs(force.sum(axis=0)).max() < 1e-14 * np.abs(force).sum()
    power = np.sum(m * np.einsum("ij,ij->i", p.vpred[:n], p.acc[:n])) + np.sum(m * p.deint[:n])
    assert abs(power) < 1e-13 * np.sum(m * np.abs(p.deint[:n]))


def test_kernel_mean_equals_h_mean_for_equal_h():
    """A periodic lattice (one h for all, from C.5) with a pressure wave and a velocity field: C.8's
    average of two equal kernels is C.7's kernel, so the accelerations and heating agree to round-off."""
    pos = _lattice(12, centred=False)
    n = pos.shape[0]
    x = pos[:, 0]
    vel = np.zeros((n, 3))
    vel[:, 0] = 0.1 * np.sin(2 * np.pi * pos[:, 1])
    vel[:, 1] = -0.2 * np.sin(2 * np.pi * x)
    eint = 1.0 + 0.3 * np.cos(2 * np.pi * x)
    out = {}
    for sym in ("h_mean", "kernel_mean"):
        ph = Physics(adaptive="asph", asph_symmetrisation=sym, periodic=True, dissipation="av")
        p = _particles(ph, pos, vel=vel, h=0.1, mass=1.0 / n, eint=eint)
        _evaluate(ph, p, times=3)
        order = np.argsort(p.ids[:n])
        out[sym] = (p.acc[:n][order], p.deint[:n][order], p.h[:n][order], p.nnb[:n][order])
    a7, e7, h7, nn7 = out["h_mean"]
    a8, e8, h8, nn8 = out["kernel_mean"]
    assert np.ptp(h7) < 1e-12 * h7.mean()
    assert np.array_equal(nn7, nn8)
    assert np.abs(a8 - a7).max() < 1e-12 * np.abs(a7).max()
    assert np.abs(e8 - e7).max() < 1e-12 * np.abs(e7).max()


# -- grad-h: the h-rho solve ----------------------------------------------------------------------
@pytest.mark.parametrize("where", ["plummer", "lattice"])
def test_gradh_h_and_rho_are_consistent(where):
    """After the solve, |h_i - eta (m_i/rho_i)^(1/3)| / h_i < tol for every particle below the cap,
    rho_i being the brute-force sum_j m_j W(r_ij, h_i) (not the engine's loop); capped particles hold
    h_max with f_i = 1. On a uniform lattice Omega_i = 1 up to the lattice's error of d rho/dh."""
    rho0 = 1.0
    if where == "plummer":
        pos, rho0 = _plummer()
        ph = Physics(adaptive="asph", asph_grad_h=True, dissipation="none", asph_h_max=0.3)
    else:
        pos = _lattice(14, centred=False)
        ph = Physics(adaptive="asph", asph_grad_h=True, dissipation="none", periodic=True)
    n = pos.shape[0]
    p = _particles(ph, pos, h=0.1, rho=rho0, mass=1.0 / n)
    sc = _evaluate(ph, p)
    assert sc.gradh_residual < TOL and sc.gradh_iterations < 30
    eta = asph_eta(3, 2.0, 40.0)
    h = p.h[:n]
    capped = h >= ph.asph_h_max
    rows = np.random.default_rng(0).choice(np.flatnonzero(~capped), 150, replace=False)
    rho = _brute_density(p, rows) if where == "plummer" else None
    if where == "lattice":
        # periodic: the loop's rho is checked on the lattice's uniform value instead (every particle equal)
        rho = p.rho[rows]
        assert np.ptp(p.rho[:n]) < 1e-12 * p.rho[:n].mean()
    resid = np.abs(h[rows] - eta * (p.mass[rows] / rho) ** (1 / 3)) / h[rows]
    assert resid.max() < TOL, resid.max()
    resid_all = np.abs(h[~capped] - eta * (p.mass[:n][~capped] / p.rho[:n][~capped]) ** (1 / 3)) / h[~capped]
    assert resid_all.max() < TOL
    omega = 1.0 / p.fgradh[:n]
    if where == "plummer":
        assert capped.any() and np.all(p.fgradh[:n][capped] == 1.0)
        assert np.abs(p.rho[rows] / rho - 1).max() < 1e-12
    else:
        assert np.abs(omega - 1.0).max() < LATTICE_OMEGA, np.abs(omega - 1.0).max()


@pytest.mark.parametrize("dim, n_side", [(1, 200), (2, 40)])
def test_gradh_constraint_in_1d_and_2d(dim, n_side):
    """C.5's eta in 1D (N_p/(2l)) and 2D ((N_p/pi)^(1/2)/l): a jittered periodic lattice solves to the
    tolerance, and h is C.5's h of the solved density (h/dx = N_p/(2l) = 10 in 1D; 1.78 in 2D)."""
    g = (np.arange(n_side) + 0.5) / n_side
    if dim == 2:
        X, Y = np.meshgrid(g, g, indexing="ij")
        pos = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    else:
        pos = np.column_stack([g, np.zeros_like(g), np.zeros_like(g)])
    rng = np.random.default_rng(1)
    pos[:, :dim] = (pos[:, :dim] + rng.uniform(-0.1, 0.1, (pos.shape[0], dim)) / n_side) % 1.0
    n = pos.shape[0]
    ph = Physics(dim=dim, adaptive="asph", asph_grad_h=True, dissipation="none", periodic=True)
    p = _particles(ph, pos, h=0.05, mass=1.0 / n)
    sc = _evaluate(ph, p)
    eta = asph_eta(dim, 2.0, 40.0)
    resid = np.abs(p.h[:n] - eta * (p.mass[:n] / p.rho[:n]) ** (1 / dim)) / p.h[:n]
    assert resid.max() < TOL and sc.gradh_iterations < 10
    assert np.median(p.h[:n]) * n_side == pytest.approx(10.0 if dim == 1 else 1.7841, rel=0.01)


#: |Omega - 1| of a simple cubic lattice at the grad-h h (1.06 spacings for N_p = 40, cubic kernel): the
#: lattice sum's d rho/dh, measured 1.3e-2 (the continuum value is 0).
LATTICE_OMEGA = 0.02


# -- grad-h: conservation -------------------------------------------------------------------------
IC = {"type": "blob", "n": 1500, "radius": 0.5, "mass": 1.0, "eint": 0.05, "omega": [0.2, 0.0, 0.5],
      "v_bulk": [0.1, -0.05, 0.02], "centre": [0.0, 0.0, 0.0], "h_factor": 1.2, "seed": 4}


def _blob(arrangement="lattice", c=0.2, dissipation="none", **options):
    arrays = blob(dict(IC, arrangement=arrangement), 3, 5 / 3)
    ph = Physics(adaptive="asph", dissipation=dissipation, asph_h_max=1.0, c_cfl=c, c_force=c, gamma=5 / 3,
                 **options)
    p = Particles(arrays["pos"].shape[0], effects=ph.effects())
    p.add(arrays["pos"], arrays["vel"], arrays["mass"], arrays["h"], arrays["rho"], arrays["eint"])
    return Simulation(ph, p)


def test_gradh_conserves_momentum_and_angular_momentum():
    """A rotating, drifting random blob expanding into vacuum with AV: round-off (1e-13 of sum m|v|)."""
    sim = _blob("random", dissipation="av", asph_grad_h=True)
    p = sim.p
    before = sim.totals()
    scale = float(np.sum(p.mass[: p.n] * np.linalg.norm(p.vel[: p.n], axis=1)))
    sim.advance_to(0.5)
    after = sim.totals()
    assert sim.step_count > 10
    assert np.linalg.norm(after["momentum"] - before["momentum"]) / scale < 1e-13
    lscale = float(np.sum(p.mass[: p.n] * np.linalg.norm(np.cross(p.pos[: p.n], p.vel[: p.n]), axis=1)))
    assert np.linalg.norm(after["angular_momentum"] - before["angular_momentum"]) / lscale < 1e-12


def _adiabatic(grad_h, c):
    """Energy error and largest entropy error of the lattice blob's expansion to t = 0.5, no dissipation."""
    sim = _blob("lattice", c=c, asph_grad_h=grad_h)
    p, n, g = sim.p, sim.p.n, 5 / 3
    entropy0 = np.empty(n)
    entropy0[p.ids[:n]] = p.pres[:n] / p.rho[:n] ** g
    e0 = sim.totals()["energy"]
    sim.advance_to(0.5)
    energy = abs(sim.totals()["energy"] - e0) / e0
    # The summation density of the state reached, with the h that goes with it (the next evaluation's).
    sim.scheme.derivatives(p)
    entropy = (g - 1) * p.eint[:n] * p.rho[:n] ** (1 - g)
    return energy, float(np.abs(entropy / entropy0[p.ids[:n]] - 1).max())


def test_gradh_adiabatic_expansion_keeps_entropy_and_energy_to_second_order():
    """Without dissipation each particle's p/rho^gamma is constant (the known answer). grad-h: its
    largest error falls as dt^2 (x4 per halving, > 3 asserted) and is < 1e-2 at c = 0.2, because
    deps_i/dt = (p_i/rho_i^2) d rho_i/dt holds exactly for the summation density with h_i = h_i(rho_i)
    (C.11-C.12). Plain ASPH: the h-derivative terms are missing and the error stays ~0.2 whatever the
    step. Total energy: both forms conserve sum m (eps + v^2/2) exactly in continuous time (pairwise
    terms), so both errors are the leapfrog's, O(dt^2): bound = 1.5 x (dt ratio)^2 x the c = 0.2
    error; grad-h's within 1.5x of plain ASPH's (measured 1.17x: the grad-h factors f_i up to ~3 at
    the free surface stiffen it a little)."""
    res = {g: [_adiabatic(g, c) for c in (0.2, 0.1, 0.05)] for g in (False, True)}
    e_plain, s_plain = (list(v) for v in zip(*res[False]))
    e_gh, s_gh = (list(v) for v in zip(*res[True]))
    print("energy plain", e_plain, "grad-h", e_gh, "entropy plain", s_plain, "grad-h", s_gh)
    assert s_gh[0] < 1e-2
    assert s_gh[0] / s_gh[1] > 3.0 and s_gh[1] / s_gh[2] > 3.0, s_gh
    assert min(s_plain) > 0.1 and s_plain[2] > 0.8 * s_plain[0], s_plain
    assert s_gh[2] < 1e-2 * s_plain[2]
    for k, ratio in ((1, 0.5), (2, 0.25)):
        assert e_gh[k] < 1.5 * ratio**2 * e_gh[0], e_gh
        assert e_plain[k] < 1.5 * ratio**2 * e_plain[0], e_plain
    assert max(e_gh) < 1e-3
    assert all(a < 1.5 * b for a, b in zip(e_gh, e_plain)), (e_gh, e_plain)


@pytest.mark.slow  # ~40 s in CI; grad-h's constraint, consistency and conservation tests stay in CI
def test_gradh_sod_tube_is_as_accurate_as_plain_asph(tmp_path):
    """Sod (gamma = 1.4, 400 per length, t = 0.2) with ASPH at the accuracy study's setting (N_p = 40:
    h = 10 spacings in 1D). Measured L1(rho): plain ASPH 0.0142, grad-h 0.0221 (1.56x; 200 per length:
    0.0235 and 0.0375). The excess is the rarefaction fan, displaced by about one particle spacing at
    every resolution (docs/physics.md): the same order of error, converging at the same first order, so
    the bound is 1.7x the plain ASPH's, and 0.025 absolute. eps > 0 and finite throughout."""
    l1 = {}
    for gh in (False, True):
        out = tmp_path / f"gradh{gh}"
        record = run_scene(SCENES / "sod.yaml", out, overrides=[("physics.adaptive", "asph"),
                                                                ("physics.asph.grad_h", gh)])
        assert record["status"] == "completed"
        err = sod_errors(list_snapshots(out)[-1])
        assert err["finite"] and err["min_eint"] > 0.0
        l1[gh] = err["L1_rho"]
    assert l1[True] < 1.7 * l1[False], l1
    assert l1[True] < 0.025 and l1[False] < 0.016, l1


# -- scene keys, case ids, refusals ---------------------------------------------------------------
def _scene(**physics):
    return validate({"name": "t", "dimension": 3, "physics": dict(physics),
                     "initial_conditions": {"type": "blob", "n": 10}, "time": {"t_end": 1.0}})


def test_defaults_and_case_ids():
    default = _scene(adaptive="asph")
    assert default["physics"]["asph"] == {"n_p": 40.0, "h_max": 0.1, "symmetrisation": "h_mean", "grad_h": False,
                                          "tol": 1e-6}
    assert case_id(default) == "cubic-asph-av-g1.667-inviscid"
    c8 = _scene(adaptive="asph", asph={"symmetrisation": "kernel_mean"})
    assert case_id(c8) == "cubic-asph-av-g1.667-inviscid-kmean"
    gh = _scene(adaptive="asph", asph={"grad_h": True})
    assert case_id(gh) == "cubic-asph-av-g1.667-inviscid-gradh"
    both = _scene(adaptive="asph", asph={"grad_h": True, "symmetrisation": "kernel_mean"})
    assert case_id(both) == "cubic-asph-av-g1.667-inviscid-kmean-gradh"
    text = dump(both)
    assert "symmetrisation: kernel_mean" in text and "grad_h: true" in text


@pytest.mark.parametrize("physics, time, message", [
    ({"asph": {"grad_h": True}}, {}, "physics.asph.grad_h: true needs physics.adaptive: 'asph'"),
    ({"asph": {"symmetrisation": "kernel_mean"}}, {}, "physics.asph.symmetrisation: 'kernel_mean' needs "
                                                      "physics.adaptive: 'asph'"),
    ({"kernel": "erf", "adaptive": "asph", "asph": {"grad_h": True}}, {},
     "physics.adaptive: 'asph' is not allowed with kernel 'erf'"),
    ({"adaptive": "asph", "refine": True, "asph": {"grad_h": True}}, {},
     "physics.refine: true cannot be used with physics.asph.grad_h: true"),
    ({"adaptive": "asph", "density": "continuity", "asph": {"grad_h": True}}, {},
     "physics.density: 'continuity' cannot be used with physics.asph.grad_h: true"),
    ({"adaptive": "asph", "asph": {"grad_h": True}}, {"block_levels": 2},
     "time.block_levels: 2 cannot be used with physics.asph.grad_h: true"),
    ({"adaptive": "asph", "asph": {"symmetrisation": "mean"}}, {}, "physics.asph.symmetrisation: invalid value"),
])
def test_refusals(physics, time, message):
    with pytest.raises(SceneError) as err:
        validate({"name": "t", "dimension": 3, "physics": physics, "initial_conditions": {"type": "blob", "n": 10},
                  "time": {"t_end": 1.0, **time}})
    assert message in str(err.value), str(err.value)


def test_physics_refuses_what_the_scene_refuses():
    with pytest.raises(ValueError, match="asph.grad_h"):
        Physics(asph_grad_h=True)
    with pytest.raises(ValueError, match="refine"):
        Physics(adaptive="asph", asph_grad_h=True, refine=True)
    with pytest.raises(ValueError, match="asph.symmetrisation"):
        Physics(adaptive="asph", asph_symmetrisation="mean")


# -- bit-identity: skins and restarts -------------------------------------------------------------
GRADH_SEDOV = [("initial_conditions.n_side", 12), ("physics.adaptive", "asph"), ("physics.asph.grad_h", True),
               ("physics.asph.symmetrisation", "kernel_mean")]


def test_max_h_lists_with_a_skin_change_nothing(monkeypatch):
    """Sedov with C.8 + grad-h: skin 0, the default skin and a skin forced at every build give the same
    run bit for bit (the max-h variant's filtered list is the fresh list, as the default's is)."""
    from test_skin import _scene_simulation

    nbv = load_variant("lmcb.engine.neighbours", {"PAIR_H_MAX": True})
    runs = {}
    for label, skin in (("none", 0.0), ("default", Physics().skin), ("forced", 1.0)):
        with monkeypatch.context() as m:
            if label == "forced":
                m.setattr(nbv.neighbour_list, "MIN_LIFETIME", 0.0)
            runs[label] = sim = _scene_simulation(SCENES / "sedov.yaml", GRADH_SEDOV, skin)
            assert sim.scheme.neighbour_module is nbv
            sim.advance_to(0.01)
    a = runs["none"]
    assert a.scheme.neighbours.rebuilds == a.scheme.neighbours.evaluations
    for label in ("default", "forced"):
        b = runs[label]
        assert a.step_count == b.step_count and a.t == b.t
        for name in a.p.fields:
            assert np.array_equal(getattr(a.p, name)[: a.p.n], getattr(b.p, name)[: b.p.n]), (label, name)
    forced = runs["forced"].scheme.neighbours
    assert forced.rebuilds < 0.75 * forced.evaluations, (forced.rebuilds, forced.evaluations)


def test_gradh_stop_and_resume_is_bit_identical(tmp_path):
    from test_restart import _assert_same_snapshots

    over = GRADH_SEDOV + [("time.t_end", 0.01), ("output.dt_snapshot", 0.0025), ("output.dt_rates", 0.0025)]
    whole = run_scene(SCENES / "sedov.yaml", tmp_path / "whole", overrides=over)
    assert whole["status"] == "completed"
    first = run_scene(SCENES / "sedov.yaml", tmp_path / "split", overrides=over, stop_after_steps=5)
    assert first["status"] == "interrupted"
    second = run_scene(SCENES / "sedov.yaml", tmp_path / "split", overrides=over, resume=True)
    assert second["status"] == "completed" and second["steps"] == whole["steps"]
    _assert_same_snapshots(tmp_path / "whole", tmp_path / "split")
