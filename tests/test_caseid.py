"""The one case-id codec (lmcb/caseid.py, SPEC §10): every name the project makes reads back as itself."""
import pytest

from lmcb import caseid
from lmcb.engine.scene import load_scene
from lmcb.study import accuracy_cost as ac
from lmcb.study import stability
from lmcb.study.grid import Grid, GridError

from conftest import EXPERIMENTS, GRID_FILE, SCENES


@pytest.fixture(scope="module")
def grid():
    return Grid.load(GRID_FILE)


def test_every_id_of_the_full_factorial_reads_back_and_names_its_scene(grid):
    """`lmcb cases --selection full`: each id parses into the grid's axes and formats back to itself,
    and the scene it resolves to (smoke profile) has that id (``Grid.scene`` checks it)."""
    full = grid.cases("full")
    assert len(full) == 1620 and len(set(full)) == len(full)
    for cid in full:
        parsed = caseid.parse(cid)
        assert str(parsed) == cid and parsed.on_grid_axes
        assert grid.parse(cid) == parsed
        assert caseid.case_id(grid.scene(cid, "smoke")) == cid


@pytest.mark.parametrize("cid, parts", [
    ("erf-const-eos_damping-refine-xsph-g1.01-inviscid",
     dict(kernel="erf", adaptive="const", dissipation="eos_damping", refine=True, xsph=True, gamma="1.01")),
    ("erf-const-eos_damping-refine-g1.667-ns2e-05", dict(refine=True, gamma="1.667", viscosity="ns2e-05")),
    ("cubic-const-av-g1.1-inviscid-condk0.001", dict(conduction="condk0.001")),
    ("cubic-const-av-g1.1-ns1e-05-condvisc", dict(viscosity="ns1e-05", conduction="condvisc")),
    ("cubic-asph-av-g1.1-nu0.00025", dict(adaptive="asph", viscosity="nu0.00025")),
    ("cubic-asph-av-g1.1-nu2.5e-05-condk1e-06-kmean-gradh",
     dict(viscosity="nu2.5e-05", conduction="condk1e-06", kmean=True, gradh=True)),
    ("wendland_c2-asph-av_mm-g1.01-inviscid-gradh", dict(kernel="wendland_c2", dissipation="av_mm", gradh=True)),
])
def test_ids_beyond_the_grid_read_back(cid, parts):
    """The ids the engine gives scenes with conduction, a constant nu, C.8's kernel average or grad-h,
    which the grid's old pattern could not read."""
    parsed = caseid.parse(cid)
    assert str(parsed) == cid
    assert {k: getattr(parsed, k) for k in parts} == parts


@pytest.mark.parametrize("overrides", [
    [],
    [("physics.conduction", {"model": "constant", "kappa": 0.001})],
    [("physics.viscosity", {"model": "turbulent", "m_shear": 1e-5, "m_bulk": 1e-5}),
     ("physics.conduction", {"model": "viscous"})],
    [("physics.viscosity", {"model": "constant", "nu_shear": 2.5e-4, "nu_bulk": 0.0})],
    [("physics.adaptive", "asph"), ("physics.asph.symmetrisation", "kernel_mean")],
    [("physics.adaptive", "asph"), ("physics.asph.grad_h", True)],
    [("physics.kernel", "erf"), ("physics.dissipation", "eos_damping"), ("physics.refine", True),
     ("physics.xsph", True), ("physics.gamma", 5 / 3)],
])
def test_the_id_of_a_scene_reads_back(overrides):
    scene = load_scene(SCENES / "lmcb.yaml", overrides)
    cid = caseid.case_id(scene)
    assert str(caseid.parse(cid)) == cid and caseid.of_scene(scene) == caseid.parse(cid)


def test_the_stability_suites_scenes_have_ids_that_read_back():
    for case in stability.load_suite(EXPERIMENTS / "stability.yaml").values():
        cid = caseid.case_id(case.scene())
        assert str(caseid.parse(cid)) == cid, case.name


def test_accuracy_cost_names_read_back():
    """Choices, their binary cases, the jobs' and the benchmark's run names of every profile."""
    study = ac.load_study(EXPERIMENTS / "accuracy_cost.yaml")
    for cid, choice in study["choices"].items():
        parsed = caseid.parse_choice(cid)
        assert parsed.choice == cid == caseid.choice_id(choice.kernel, choice.adaptive, choice.dissipation,
                                                         choice.refine)
        for g in ("1.1", "1.01"):
            case = caseid.case_of_choice(cid, g)
            assert caseid.parse(case).choice == cid and caseid.parse(case).gamma == g
        assert caseid.bench_name(cid) == f"bench-{cid}"
    for profile in study["profiles"]:
        for choice, problem, res in ac.jobs(study, profile):
            name = dict(ac.scene_overrides(study, choice, problem, res, profile))["name"]
            assert name == caseid.job_name(choice, problem, res)
            assert caseid.parse_job_name(name) == (choice, problem, res)
    for cid in [study["claim"]["lmcb_werf"], *study["claim"]["lmcb_compact"]]:
        assert str(caseid.parse(cid)) == cid


@pytest.mark.parametrize("bad", ["nonsense", "cubic-const-av-g1.1", "cubic-const-av-1.1-inviscid",
                                 "cubic-const-av-g1.1-ns2e05", "cubic-const-av-g1.1-inviscid-kmean-condvisc",
                                 "cubic-const-av-g1.1-inviscid-gradh-kmean", "Cubic-const-av-g1.1-inviscid"])
def test_what_is_not_an_id_is_refused_with_the_format(bad):
    with pytest.raises(caseid.CaseIdError, match=r"does not read as \{kernel\}-\{adaptive\}"):
        caseid.parse(bad)


def test_the_grid_refuses_ids_it_cannot_run(grid):
    with pytest.raises(GridError, match="does not read as"):
        grid.parse("nonsense")
    with pytest.raises(GridError, match="not axes of the grid"):
        grid.parse("cubic-const-av-g1.1-inviscid-kmean")
    with pytest.raises(GridError, match="viscosity 'nu0.001' is not on the grid"):
        grid.parse("cubic-const-av-g1.1-nu0.001")
    with pytest.raises(caseid.CaseIdError):
        caseid.parse_choice("cubic-fixed-av")
    with pytest.raises(caseid.CaseIdError):
        caseid.parse_job_name("ac-cubic-const-av-sod")
