"""Bad input is refused with a clear message naming the key and the allowed values, before
any output exists (SPEC §9, user demand 2: a clear error, not a traceback from numba)."""
import subprocess
import sys

import pytest
import yaml

from lmcb.engine.ics import IC_SCHEMAS
from lmcb.engine.scene import SCHEMA, SceneError, load_scene, validate

from conftest import ROOT, SCENES

SOD = yaml.safe_load((SCENES / "sod.yaml").read_text())


def _with(path: str, value):
    scene = yaml.safe_load((SCENES / "sod.yaml").read_text())
    node = scene
    keys = path.split(".")
    for key in keys[:-1]:
        node = node.setdefault(key, {})
    if value is _DELETE:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return scene


_DELETE = object()

BAD = [
    # (description, key path, value, expected fragment of the message)
    ("unknown top-level key", "viscosity", {"model": "ns"}, "unknown key(s) 'viscosity'; allowed:"),
    ("unknown nested key (typo)", "physics.gama", 1.4, "physics: unknown key(s) 'gama'; allowed: adaptive, asph, av, av_mm"),
    ("wrong type", "physics.gamma", "five thirds", "physics.gamma: 'five thirds' is not of type 'number'"),
    ("gamma <= 1", "physics.gamma", 1.0, "physics.gamma: 1.0 is less than or equal to the minimum of 1.0"),
    ("h <= 0", "initial_conditions.h_factor", 0.0,
     "initial_conditions.h_factor: 0.0 is less than or equal to the minimum of 0.0"),
    ("unknown kernel", "physics.kernel", "quintic", "physics.kernel: invalid value 'quintic'; allowed: 'cubic', "
     "'wendland_c2', 'fulk_quinn', 'gauss', 'erf'"),
    ("Werf with ASPH", "physics", {"kernel": "erf", "adaptive": "asph", "gamma": 1.4},
     "physics.adaptive: 'asph' is not allowed with kernel 'erf'"),
    ("Werf with summation density", "physics", {"kernel": "erf", "density": "summation", "gamma": 1.4},
     "physics.density: summation is not available with kernel 'erf'"),
    ("end time before start", "time", {"t_start": 1.0, "t_end": 0.5}, "time.t_end: 0.5 must exceed time.t_start"),
    ("missing end time", "time", {"c_cfl": 0.3}, "time: 't_end' is a required property"),
    ("negative Courant factor", "time.c_cfl", -0.1, "time.c_cfl: -0.1 is less than or equal to the minimum of 0.0"),
    ("unknown dissipation", "physics.dissipation", "magic", "physics.dissipation: invalid value 'magic'; allowed: "
     "'none', 'av', 'monaghan97', 'av_balsara', 'av_mm', 'eos_damping'"),
    ("Monaghan 1997 K not positive", "physics.monaghan97", {"k": 0.0},
     "physics.monaghan97.k: 0.0 is less than or equal to the minimum of 0.0"),
    ("Monaghan 1997 unknown key", "physics.monaghan97", {"alpha": 1.0},
     "physics.monaghan97: unknown key(s) 'alpha'; allowed: beta, k"),
    ("unknown conduction model", "physics.conduction", {"model": "radiative"},
     "physics.conduction.model: invalid value 'radiative'; allowed: 'none', 'constant', 'viscous'"),
    ("constant conduction without kappa", "physics.conduction", {"model": "constant"},
     "physics.conduction: model 'constant' needs kappa > 0"),
    ("negative conductivity", "physics.conduction", {"model": "constant", "kappa": -1.0},
     "physics.conduction.kappa: -1.0 is less than the minimum of 0.0"),
    ("viscous conduction without viscosity", "physics.conduction", {"model": "viscous"},
     "physics.conduction: model 'viscous' takes kappa from the viscosity (D.29) and needs "
     "physics.viscosity.model 'constant' or 'turbulent'; allowed without viscosity: 'none', 'constant'"),
    ("conduction step factor above 1", "physics.conduction", {"model": "constant", "kappa": 1.0, "c_cond": 2.0},
     "physics.conduction.c_cond: 2.0 is greater than the maximum of 1.0"),
    ("unknown initial conditions", "initial_conditions", {"type": "kelvin"}, "initial_conditions.type: invalid value "
     "'kelvin'; allowed: " + ", ".join(repr(k) for k in sorted(IC_SCHEMAS))),
    ("initial conditions of another dimension", "dimension", 3,
     "dimension: initial_conditions.type 'shock_tube' needs dimension 1 (got 3)"),
    ("periodic box too short", "boundaries.box_hi", [], "boundaries.box_hi: [] should be non-empty"),
    ("negative density in a state", "initial_conditions.left", {"rho": -1.0, "p": 1.0},
     "initial_conditions.left.rho: -1.0 is less than or equal to the minimum of 0.0"),
    ("Morris-Monaghan floor above its cap", "physics.av_mm", {"alpha0": 2.0, "alpha_max": 1.0},
     "physics.av_mm.alpha0: 2.0 exceeds physics.av_mm.alpha_max"),
]


@pytest.mark.parametrize("description, path, value, message", BAD, ids=[b[0] for b in BAD])
def test_malformed_scene_is_refused_with_its_own_message(description, path, value, message):
    with pytest.raises(SceneError) as info:
        validate(_with(path, value))
    assert message in str(info.value)


def test_messages_are_distinct():
    messages = []
    for _, path, value, _ in BAD:
        with pytest.raises(SceneError) as info:
            validate(_with(path, value))
        messages.append(str(info.value))
    assert len(set(messages)) == len(messages)


def test_missing_file_and_invalid_yaml(tmp_path):
    with pytest.raises(SceneError, match="does not exist"):
        load_scene(tmp_path / "absent.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    with pytest.raises(SceneError, match="is not valid YAML"):
        load_scene(bad)
    bad.write_text("- just\n- a list\n")
    with pytest.raises(SceneError, match="must hold a mapping"):
        load_scene(bad)


def test_initial_conditions_outside_the_periodic_box_are_refused(tmp_path):
    """Caught when the particles are built, still before anything is written."""
    res = subprocess.run([sys.executable, "-m", "lmcb.cli", "run", str(SCENES / "sod.yaml"), "--out",
                          str(tmp_path / "out"), "--set", "boundaries.box_hi=[0.5]"], cwd=ROOT,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 2
    assert "particles lie outside the periodic box" in res.stderr
    assert "Traceback" not in res.stderr
    assert not (tmp_path / "out").exists()


def test_every_schema_key_has_a_description_and_type():
    """The schema documents every key (description and type or enum), and defaults where optional."""
    def walk(node, path):
        for key, sub in node.get("properties", {}).items():
            here = f"{path}.{key}" if path else key
            if key != "type" or path:
                assert "description" in sub or sub.get("enum") or "$ref" in sub, here
            assert "type" in sub or "enum" in sub, here
            # Required keys, and the sections of optional effects (absent = the effect is off).
            exempt = ("name", "dimension", "initial_conditions", "time", "time.t_end", "binary", "domain", "injection",
                      "point_mass")
            if here not in exempt and key != "type":
                assert "default" in sub or sub.get("required"), f"{here} has no default"
            walk(sub, here)

    walk(SCHEMA, "")


def test_defaults_are_filled_and_the_resolved_scene_validates_again():
    resolved = validate(SOD)
    assert resolved["physics"]["av"] == {"alpha": 1.0, "beta": 2.0, "xi_frac": 0.01}
    assert resolved["output"]["checkpoint_every_s"] == 600.0
    # Off by default (SPEC §6), and Monaghan 1997's K = 1 (paper B.14: K ~ 1).
    assert resolved["physics"]["conduction"] == {"model": "none", "kappa": 0.0, "c_cond": 0.1}
    assert resolved["physics"]["monaghan97"] == {"k": 1.0, "beta": 1.0}
    assert validate(resolved) == resolved


def test_engine_physics_refuses_what_the_scene_schema_refuses():
    """lmcb.engine.scheme.Physics (the API below the scene files) names the key and the allowed values too."""
    from lmcb.engine.scheme import Physics

    with pytest.raises(ValueError, match=r"dissipation: invalid value 'm97'; allowed: none, av, monaghan97, "
                                         r"av_balsara, av_mm, eos_damping"):
        Physics(dissipation="m97")
    with pytest.raises(ValueError, match=r"conduction: invalid value 'heat'; allowed: none, constant, viscous"):
        Physics(conduction="heat")
    with pytest.raises(ValueError, match=r"conduction.kappa: invalid value 0.0; allowed: > 0 with model constant"):
        Physics(conduction="constant")
    with pytest.raises(ValueError, match=r"conduction: invalid value 'viscous'; allowed: none or constant when "
                                         r"viscosity is none"):
        Physics(conduction="viscous")
    with pytest.raises(ValueError, match=r"m97_k: invalid value -1.0; allowed: > 0"):
        Physics(dissipation="monaghan97", m97_k=-1.0)


def test_the_scene_schema_and_physics_declare_the_same_defaults():
    """The blob scene names nothing but defaults (cubic, av, gamma 5/3): its Physics is Physics(),
    field for field. A default changed in the schema or in ``Physics`` alone shows here."""
    import dataclasses

    from lmcb.engine.assemble import physics_from_scene
    from lmcb.engine.scheme import Physics

    ph, default = physics_from_scene(load_scene(SCENES / "blob.yaml")), Physics()
    differ = {f.name: (getattr(ph, f.name), getattr(default, f.name)) for f in dataclasses.fields(Physics)
              if getattr(ph, f.name) != getattr(default, f.name)}
    assert not differ, differ
