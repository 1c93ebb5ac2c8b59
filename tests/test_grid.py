"""The model grid (SPEC §7, §10): case ids, selections, exclusions, profiles, resolved scenes."""
import subprocess
import sys

import pytest

from lmcb.engine import scene as scene_mod
from lmcb.caseid import case_id
from lmcb.study.grid import Grid, GridError

from conftest import GRID_FILE

SPEC_PAPER_CASES = """
cubic-const-av-g1.1-inviscid              cubic-const-av-g1.01-inviscid
cubic-asph-av-g1.1-inviscid               cubic-asph-av-g1.01-inviscid
wendland_c2-const-av-g1.1-inviscid        wendland_c2-const-av-g1.01-inviscid
wendland_c2-asph-av-g1.1-inviscid         wendland_c2-asph-av-g1.01-inviscid
erf-const-av-g1.1-inviscid                cubic-asph-av_balsara-g1.01-inviscid
erf-const-av-refine-g1.1-inviscid         cubic-asph-av_mm-g1.01-inviscid
erf-const-av-xsph-g1.1-inviscid           wendland_c2-asph-av_balsara-g1.01-inviscid
erf-const-eos_damping-refine-g1.1-inviscid  wendland_c2-asph-av_mm-g1.01-inviscid
cubic-const-av-g1.667-inviscid            erf-const-av-g1.01-inviscid
erf-const-eos_damping-refine-g1.667-ns1e-05  erf-const-av-refine-g1.01-inviscid
erf-const-eos_damping-refine-g1.667-ns2e-05  erf-const-eos_damping-refine-g1.01-inviscid
erf-const-eos_damping-refine-g1.1-ns2e-05    erf-const-eos_damping-refine-xsph-g1.01-inviscid
erf-const-eos_damping-refine-g1.01-ns2e-05
""".split()


@pytest.fixture(scope="module")
def grid():
    return Grid.load(GRID_FILE)


def test_paper_selection_is_the_specs_25_cases(grid):
    assert sorted(grid.cases("paper")) == sorted(SPEC_PAPER_CASES)
    assert len(SPEC_PAPER_CASES) == 25


def test_every_paper_case_resolves_to_a_valid_scene_whose_id_is_its_own(grid):
    for profile in ("smoke", "quick", "paper"):
        for cid in grid.cases("paper"):
            scene = grid.scene(cid, profile)
            assert scene["name"] == cid
            assert case_id(scene) == cid
            # the printed YAML is what `lmcb run` accepts: it validates again unchanged
            assert scene_mod.validate(scene_mod.load_yaml(scene_mod.dump(scene))) == scene


def test_paper_profile_uses_the_papers_resolution(grid):
    w3 = grid.scene("cubic-const-av-g1.1-inviscid", "paper")
    w1 = grid.scene("wendland_c2-const-av-g1.1-inviscid", "paper")
    werf = grid.scene("erf-const-av-refine-g1.01-inviscid", "paper")
    assert w3["injection"]["h"] == 5e-3 and w1["injection"]["h"] == 1e-2 and werf["injection"]["h"] == 5e-3
    assert w3["injection"]["delta"] == 5e-3
    assert w3["time"]["t_end"] == 100 and werf["time"]["t_end"] == 150  # SPEC §7: that Werf run to 150
    assert w3["physics"]["gamma"] == 1.1
    assert grid.scene("cubic-const-av-g1.667-inviscid", "paper")["physics"]["gamma"] == pytest.approx(5 / 3)


def test_profiles_scale_h_delta_and_time_together(grid):
    paper = grid.scene("cubic-const-av-g1.1-inviscid", "paper")
    for name in ("quick", "smoke"):
        prof = grid.profile(name)
        s = grid.scene("cubic-const-av-g1.1-inviscid", name)
        assert s["injection"]["h"] == pytest.approx(paper["injection"]["h"] * prof.scale)
        assert s["injection"]["delta"] == pytest.approx(paper["injection"]["delta"] * prof.scale)
        assert s["injection"]["h"] / s["injection"]["delta"] == pytest.approx(1.0)  # same h / delta
        assert s["time"]["t_end"] == pytest.approx(100 * prof.t_end_factor)


def test_viscous_cases_get_the_turbulent_model_with_equal_m(grid):
    s = grid.scene("erf-const-eos_damping-refine-g1.667-ns2e-05", "paper")
    v = s["physics"]["viscosity"]
    assert v["model"] == "turbulent" and v["m_shear"] == v["m_bulk"] == 2e-5
    assert s["physics"]["refine"] and s["physics"]["dissipation"] == "eos_damping"


def test_full_factorial_excludes_werf_with_asph(grid):
    full = grid.cases("full")
    assert not any(c.startswith("erf-asph") for c in full)
    assert set(SPEC_PAPER_CASES) <= set(full)
    # 5 kernels x 2 adaptive - erf/asph = 9, x 5 dissipations x 2 x 2 x 3 gammas x 3 viscosities
    assert len(full) == 9 * 5 * 2 * 2 * 3 * 3


@pytest.mark.parametrize("bad, words", [
    ("erf-asph-av-g1.1-inviscid", ["excluded", "Werf", "constant h"]),
    ("cubic-const-av-g1.2-inviscid", ["gamma", "'1.2'", "allowed: 1.667, 1.1, 1.01"]),
    ("quartic-const-av-g1.1-inviscid", ["kernel", "allowed: cubic"]),
    ("cubic-const-viscous-g1.1-inviscid", ["dissipation", "allowed: av"]),
    ("cubic-const-av-g1.1-ns3e-05", ["viscosity", "allowed: inviscid, ns1e-05, ns2e-05"]),
    ("not-a-case", ["does not read as"]),
])
def test_bad_case_ids_are_refused_by_name(grid, bad, words):
    with pytest.raises(GridError) as err:
        grid.scene(bad, "quick")
    for w in words:
        assert w in str(err.value)


def test_unknown_profile_and_selection(grid):
    with pytest.raises(GridError, match="profile 'fast' does not exist; allowed: paper, quick, smoke"):
        grid.scene("cubic-const-av-g1.1-inviscid", "fast")
    with pytest.raises(GridError, match="selection 'some' does not exist; allowed: paper, full, quick"):
        grid.cases("some")


def test_profile_scene_keys_reach_every_case(grid):
    assert grid.profile("smoke").scene == {"injection.opening_measure": "full"}
    for cid in grid.cases("paper")[:5]:
        assert grid.scene(cid, "smoke")["injection"]["opening_measure"] == "full"
        assert grid.scene(cid, "quick")["injection"]["opening_measure"] == "half"  # the binary scene's


def test_profile_block_steps_go_only_where_the_physics_allows_them(grid):
    """A profile's block_levels reach the cases whose physics the block scheme advances: every case of
    the grid (every dissipation, inviscid or with the turbulent viscosity; none has conduction)."""
    levels = grid.profile("quick").block_levels
    assert levels > 0
    for cid in grid.cases("paper"):
        scene = grid.scene(cid, "quick")
        ph = scene["physics"]
        allowed = ph["conduction"]["model"] == "none"
        assert scene["time"]["block_levels"] == (levels if allowed else 0), cid
        assert grid.scene(cid, "paper")["time"]["block_levels"] == grid.profile("paper").block_levels * allowed


def test_numerics_rules_set_their_keys_on_the_cases_they_name_at_every_profile(grid):
    """grid.yaml `numerics`: the damped EoS takes C_cfl = 0.15 (its energy budget), every other
    case keeps the base scene's 0.3, at every profile."""
    for profile in grid.profiles:
        for cid in grid.cases("paper"):
            scene = grid.scene(cid, profile)
            damped = scene["physics"]["dissipation"] == "eos_damping"
            assert scene["time"]["c_cfl"] == (0.15 if damped else 0.3), (cid, profile)


def test_a_numerics_rule_off_the_grid_is_refused_on_load(grid, tmp_path):
    text = (grid.base_scene_path.parent.parent / "grid.yaml").read_text()
    text = text.replace("base_scene: scenes/lmcb.yaml", "base_scene: " + str(grid.base_scene_path))
    bad = tmp_path / "grid.yaml"
    bad.write_text(text.replace("  - when: {dissipation: eos_damping}\n    scene: {time.c_cfl: 0.15}",
                                "  - when: {dissipation: eos_dampng}\n    scene: {time.c_cfl: 0.15}"))
    with pytest.raises(GridError, match="numerics.0..when.dissipation: 'eos_dampng' is not on the grid; allowed: av"):
        Grid.load(bad)
    bad.write_text(text.replace("  - when: {dissipation: eos_damping}\n    scene: {time.c_cfl: 0.15}",
                                "  - when: {dissipaton: eos_damping}\n    scene: {time.c_cfl: 0.15}"))
    with pytest.raises(GridError, match="'dissipaton' is not an axis"):
        Grid.load(bad)
    bad.write_text(text.replace("scene: {time.c_cfl: 0.15}", "scene: {time.c_cfll: 0.15}"))
    with pytest.raises(GridError, match="c_cfll"):
        Grid.load(bad).scene("erf-const-eos_damping-refine-g1.1-inviscid", "quick")


def test_a_profile_names_its_selection_and_a_listed_selection_is_a_subset_of_the_paper(grid, tmp_path):
    quick = grid.cases(grid.profile("quick").selection)
    assert set(quick) < set(grid.cases("paper"))
    assert grid.profile("paper").selection == "paper"
    text = (grid.base_scene_path.parent.parent / "grid.yaml").read_text()
    bad = tmp_path / "grid.yaml"
    bad.write_text(text.replace("base_scene: scenes/lmcb.yaml", "base_scene: " + str(grid.base_scene_path))
                   .replace("  quick:\n    - cubic-const-av-g1.1-inviscid", "  quick:\n    - cubic-const-av-g1.2-inviscid", 1))
    with pytest.raises(GridError, match="selections.quick: cubic-const-av-g1.2-inviscid not in the paper selection"):
        Grid.load(bad)
    bad.write_text(text.replace("base_scene: scenes/lmcb.yaml", "base_scene: " + str(grid.base_scene_path))
                   .replace("selection: quick", "selection: fastest", 1))
    with pytest.raises(GridError, match="profiles.quick.selection: 'fastest' does not exist"):
        Grid.load(bad)


def test_typo_in_the_grid_file_fails_on_load(tmp_path):
    text = (Grid.load(GRID_FILE).base_scene_path.parent.parent / "grid.yaml").read_text()
    bad = tmp_path / "grid.yaml"
    bad.write_text(text.replace("base_scene: scenes/lmcb.yaml", "base_scene: scenes/lmcb.yaml\nbase_scen: x"))
    with pytest.raises(GridError, match="base_scen"):
        Grid.load(bad)
    bad.write_text(text.replace("cubic-const-av-g1.1-inviscid: {t_end: 100}", "cubic-const-av-g1.3-inviscid: {t_end: 100}"))
    with pytest.raises(GridError, match="gamma '1.3'"):
        Grid.load(bad)


def _lmcb(*args):
    return subprocess.run([sys.executable, "-m", "lmcb.cli", *args], capture_output=True, text=True)


def test_cli_cases_and_case():
    out = _lmcb("cases", "--profile", "smoke")
    assert out.returncode == 0 and out.stdout.split() == Grid.load(GRID_FILE).cases("paper")
    out = _lmcb("case", "erf-const-av-refine-g1.01-inviscid", "--profile", "paper")
    assert out.returncode == 0
    scene = scene_mod.load_yaml(out.stdout)
    assert scene["name"] == "erf-const-av-refine-g1.01-inviscid" and scene["time"]["t_end"] == 150
    out = _lmcb("case", "erf-asph-av-g1.1-inviscid")
    assert out.returncode == 2 and "excluded" in out.stderr and "Traceback" not in out.stderr
    out = _lmcb("cases", "--profile", "nope")
    assert out.returncode == 2 and "allowed: paper, quick, smoke" in out.stderr
