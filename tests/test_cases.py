"""Every physics option shows up in the case id and in the resolved YAML (SPEC §10)."""
import pytest
import yaml

from lmcb.caseid import case_id
from lmcb.engine.scene import dump, load_scene

from conftest import SCENES


@pytest.mark.parametrize("overrides, expected", [
    ([], "cubic-const-av-g1.1-inviscid"),
    ([("physics.kernel", "wendland_c2"), ("physics.adaptive", "asph"), ("physics.dissipation", "av_mm"),
      ("physics.gamma", 1.01)], "wendland_c2-asph-av_mm-g1.01-inviscid"),
    ([("physics.kernel", "erf"), ("physics.density", "continuity"), ("physics.dissipation", "eos_damping"),
      ("physics.refine", True), ("physics.xsph", True), ("physics.gamma", 1.01)],
     "erf-const-eos_damping-refine-xsph-g1.01-inviscid"),
    ([("physics.dissipation", "av_balsara"), ("physics.adaptive", "asph"), ("physics.gamma", 5 / 3)],
     "cubic-asph-av_balsara-g1.667-inviscid"),
    ([("physics.kernel", "erf"), ("physics.dissipation", "eos_damping"), ("physics.refine", True),
      ("physics.gamma", 5 / 3), ("physics.viscosity", {"model": "turbulent", "m_shear": 1e-5, "m_bulk": 1e-5})],
     "erf-const-eos_damping-refine-g1.667-ns1e-05"),
    ([("physics.dissipation", "monaghan97"), ("physics.gamma", 5 / 3)], "cubic-const-monaghan97-g1.667-inviscid"),
    ([("physics.conduction", {"model": "constant", "kappa": 0.001})], "cubic-const-av-g1.1-inviscid-condk0.001"),
    ([("physics.viscosity", {"model": "turbulent", "m_shear": 1e-5, "m_bulk": 1e-5}),
      ("physics.conduction", {"model": "viscous"})], "cubic-const-av-g1.1-ns1e-05-condvisc"),
])
def test_case_id_spells_out_every_option(overrides, expected):
    scene = load_scene(SCENES / "lmcb.yaml", overrides)
    assert case_id(scene) == expected
    resolved = yaml.safe_load(dump(scene))
    for key, value in overrides:
        section, name = key.split(".")
        if isinstance(value, dict):
            assert {k: resolved[section][name][k] for k in value} == value
        else:
            assert resolved[section][name] == value
