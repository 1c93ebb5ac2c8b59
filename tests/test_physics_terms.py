"""The dissipation registry (lmcb.engine.physics.terms): one declaration reaches the scene schema,
Physics, the particle arrays and the step."""
import dataclasses

import numpy as np
import pytest
import yaml
from conftest import SCENES

from lmcb.engine import scene as scene_mod
from lmcb.engine.particles import FIELDS, OPTIONAL_FIELDS, Particles
from lmcb.engine.physics import terms
from lmcb.engine.physics.terms import Dissipation, Param
from lmcb.engine.scheme import BLOCK_STEP_OPTIONS, DISSIPATIONS, Physics

BOUNDS = ("minimum", "exclusiveMinimum", "maximum", "exclusiveMaximum")


def _blob(**physics):
    raw = yaml.safe_load((SCENES / "blob.yaml").read_text())
    raw.setdefault("physics", {}).update(physics)
    return raw


def test_the_scene_schema_is_the_registry():
    """physics.dissipation's values are the registered names; each term's block holds its params' keys
    with their declared defaults, and a resolved scene fills them in."""
    props = scene_mod.PHYSICS_SCHEMA["properties"]
    assert props["dissipation"]["enum"] == list(terms.DISSIPATIONS) == list(DISSIPATIONS)
    resolved = scene_mod.validate(_blob())
    for term in terms.DISSIPATIONS.values():
        assert term.summary in props["dissipation"]["description"]
        if term.block is None:
            continue
        keys = {p.key: p.default for p in term.params if p.key is not None}
        assert set(props[term.block]["properties"]) == set(keys)
        assert resolved["physics"][term.block] == keys


def test_physics_defaults_and_bounds_come_from_the_params():
    """Physics() holds every param's declared default; a value beyond a declared bound is refused by
    Physics naming the attribute, and by the scene naming its key path."""
    default = Physics()
    params = terms.parameters()
    assert {f.name for f in dataclasses.fields(Physics)} >= set(params)
    bounded = 0
    for attr, param in params.items():
        assert getattr(default, attr) == param.default
        for bound in BOUNDS:
            if bound not in param.schema:
                continue
            limit = param.schema[bound]
            bad = limit - 1.0 if "inimum" in bound else limit + 1.0
            if bound.startswith("exclusive"):
                bad = limit
            with pytest.raises(ValueError, match=rf"^{attr}: invalid value"):
                Physics(**{attr: bad})
            if param.key is not None:
                term = next(t for t in terms.DISSIPATIONS.values() if param in t.params)
                with pytest.raises(scene_mod.SceneError, match=rf"physics\.{term.block}\.{param.key}"):
                    scene_mod.validate(_blob(**{term.block: {param.key: bad}}))
            bounded += 1
    assert bounded >= 8  # alpha, beta, xi_frac, m97_k, m97_beta, eos_k, eos_r, mm_*: all declare one


def test_a_terms_particle_arrays_exist_only_when_it_is_on():
    """Each term's fields are optional fields of its own; they are allocated, with their initial
    values, only for the particles of a scene that uses it."""
    for term in terms.DISSIPATIONS.values():
        for name, spec in term.fields.items():
            assert FIELDS[name] == spec and OPTIONAL_FIELDS[name] == term.name
    on = Particles(8, effects=Physics(dissipation="av_mm").effects())
    off = Particles(8, effects=Physics(dissipation="av").effects())
    for p in (on, off):
        p.add(np.zeros((2, 3)), np.zeros((2, 3)), 1.0, 0.1, 1.0, 1.0)
    assert np.array_equal(on.alpha[:2], [1.0, 1.0]) and np.array_equal(on.alphapred[:2], [1.0, 1.0])
    assert "alpha" not in off.fields and off.alpha.shape == (0,)


def test_combination_rules_and_flags_of_the_terms():
    """The flags each term declares are what the scheme and the grid read."""
    assert Physics(dissipation="av_balsara").curl  # the switch needs curl v
    assert BLOCK_STEP_OPTIONS["dissipation"] == tuple(n for n, t in terms.DISSIPATIONS.items() if t.block_steps)
    assert set(BLOCK_STEP_OPTIONS["dissipation"]) == {"none", "av", "av_balsara", "av_mm", "eos_damping"}
    assert Physics(dissipation="eos_damping").term.stiff and not Physics().term.stiff
    assert Physics(dissipation="eos_damping").term.stiff_rows is not None  # what block steps reject on
    with pytest.raises(ValueError, match="needs stiff_rows"):
        terms.Dissipation("stiff_test", "NONE", "x", stiff=True, block_steps=True)
    with pytest.raises(scene_mod.SceneError, match=r"physics.av_mm.alpha0: 0.5 exceeds physics.av_mm.alpha_max"):
        scene_mod.validate(_blob(dissipation="av_mm", av_mm={"alpha0": 0.5, "alpha_max": 0.4}))
    with pytest.raises(scene_mod.SceneError, match=r"'molecules' needs the `binary` section"):
        scene_mod.validate(_blob(eos_damping={"number_density": "molecules"}))


def test_register_refuses_a_second_declaration():
    """A name, a scene block or a Physics attribute is declared once; the registry is left as it was."""
    before = dict(terms.DISSIPATIONS)
    with pytest.raises(ValueError, match="registered twice"):
        terms.register(Dissipation("av", "AV", "again"))
    with pytest.raises(ValueError, match="physics.av_mm is already declared"):
        terms.register(Dissipation("other", "AV_ALPHA", "x", block="av_mm",
                                   params=(Param("other_c", "c", 1.0, {"type": "number"}),)))
    with pytest.raises(ValueError, match=r"attribute\(s\) \['mm_c'\] already declared"):
        terms.register(Dissipation("other", "AV_ALPHA", "x", block="other",
                                   params=(Param("mm_c", "c", 1.0, {"type": "number"}),)))
    with pytest.raises(ValueError, match="params need a scene block"):
        Dissipation("other", "AV", "x", params=(Param("other_c", "c", 1.0, {"type": "number"}),))
    assert terms.DISSIPATIONS == before


def test_a_param_reports_what_its_schema_allows():
    p = Param("x", "x", 1.0, {"type": "number", "exclusiveMinimum": 0.0, "maximum": 2.0})
    assert p.problem(1.0) is None and p.problem(0.0) == "> 0" and p.problem(3.0) == "<= 2"
    assert p.problem("a") == "a number" and p.problem(True) == "a number"
    e = Param(None, "mode", "a", {"enum": ["a", "b"]})
    assert e.problem("b") is None and e.problem("c") == "a, b"


def test_damped_excess_fades_in_with_the_approach_speed_when_asked():
    """physics.eos_damping.approach: 0 (default) gives an approaching pair the whole excess
    ex_i + ex_j at any approach speed, a jump as v_ij . r_ij changes sign; a > 0 scales it by
    the approach speed over a c_ij, capped at 1: continuous in v, the same excess beyond a c_ij."""
    import importlib

    from lmcb.engine.scheme import Physics
    from lmcb.engine.variants import load_variant

    def dissipation(approach, vr, r=0.1, c=2.0):
        ph = Physics(dissipation="eos_damping", eos_approach=approach, gamma=1.1)
        loops = load_variant("lmcb.engine.step_loops", ph.variant_constants())
        pair = importlib.import_module(loops.__name__ + ".pair")
        return pair._pair_dissipation(vr, r * r, 1.0 / r, 0.05, c, c, 1.0, 1.0, 0.0, 0.0, 3.0, 4.0,
                                      0.0, 0.0, 0.0, 0.0, 0.0, np.zeros(2), 0, 1)[2]

    c, r = 2.0, 0.1
    assert dissipation(0.0, -1e-9 * r * c) == dissipation(0.0, -r * c) == 7.0  # a jump at vr = 0
    assert dissipation(0.0, +1e-9) == 0.0 and dissipation(0.3, +1e-9) == 0.0
    assert dissipation(0.3, -0.15 * r * c) == pytest.approx(3.5, rel=1e-12)  # half way up the ramp
    assert dissipation(0.3, -1e-9 * r * c) == pytest.approx(7.0 * 1e-9 / 0.3, rel=1e-9)
    assert dissipation(0.3, -0.3 * r * c) == pytest.approx(7.0) and dissipation(0.3, -2 * r * c) == 7.0
