"""The stability suite of hard cases (issue 7; experiments/stability.yaml, lmcb/study/stability.py,
analysis/stability.py).

Every case runs once (module fixture, ~30 s in all), then each is judged: the run completed (or,
for a case that crosses a limit on purpose, stopped with its clear error), every value finite,
rho > 0 and eps > 0, the energy error within the case's stated bound, the health counters in
record.json, and the case's own check against what the physics says (exact Riemann heat,
Sedov radius, ballistic drift, ...). The suite's table lists every case.
"""
import json

import pandas as pd
import pytest

from lmcb.study import stability

from conftest import EXPERIMENTS, SESSION_OUTPUTS

SUITE = EXPERIMENTS / "stability.yaml"
CASES = stability.load_suite(SUITE)
SHORT = [name for name, case in CASES.items() if not case.long]
LONG = [name for name, case in CASES.items() if case.long]
HEALTH_KEYS = {"nonfinite_events", "min_density", "min_internal_energy", "energy_error", "rejected_steps", "min_dt",
               "merged_pairs"}

pytestmark = pytest.mark.hard


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    """The suite's results: those of the smoke pipeline when this session ran it (its `stability`
    rule runs the same short cases with the same code: CI runs them once), else a run of our own."""
    piped = SESSION_OUTPUTS.get("smoke_results")
    if piped is not None and (piped / "stability" / "stability.csv").is_file():
        out = piped / "stability"
        return out, pd.read_csv(out / "stability.csv").set_index("case")
    out = tmp_path_factory.mktemp("stability")
    table = stability.run_suite(out, SUITE)
    return out, table.set_index("case")


def _assert_stable(case, row, out):
    record = json.loads((out / case.name / "record.json").read_text())
    assert HEALTH_KEYS <= set(record["health"]), sorted(record["health"])
    if case.expect_error is not None:
        assert row["verdict"] == "clear error", row["check_detail"]
        assert record["status"] == "failed" and case.expect_error in record["error"]
        assert record["health_error"]["quantity"]  # the message names what crossed the limit
        return
    assert row["verdict"] == "stable", (row["status"], row["error"], row["check_detail"])
    assert record["status"] == "completed" and record["t_reached"] == pytest.approx(record["t_end"])
    h = record["health"]
    assert h["nonfinite_events"] == 0
    assert h["min_density"] > 0 and h["min_internal_energy"] > 0
    assert h["energy_error"] <= case.energy_bound
    assert row["check_passed"], row["check_detail"]


@pytest.mark.parametrize("name", SHORT)
def test_hard_case_stays_stable(suite, name):
    out, table = suite
    _assert_stable(CASES[name], table.loc[name], out)


def test_stability_table_lists_every_case_with_its_health(suite):
    out, _ = suite
    md = (out / "stability.md").read_text()
    csv = (out / "stability.csv").read_text().splitlines()
    assert len(csv) == 1 + len(SHORT)
    for name in SHORT:
        assert name in md
    for column in ("verdict", "min_density", "min_internal_energy", "energy_error", "energy_bound", "rejected_steps"):
        assert column in csv[0]


def test_the_time_step_error_names_what_collapsed(suite):
    """The receding Werf pair's continuity density collapses (docs/stability.md): the dt_min message
    names the limiting condition and particle, and the density and div v that drove it there."""
    out, _ = suite
    error = json.loads((out / "werf_pair_receding_in_vacuum" / "record.json").read_text())["error"]
    assert "limited by the courant condition of particle id" in error, error
    rho = float(error.split("rho = ")[1].split(",")[0])
    divv = float(error.split("div v = ")[1].split(")")[0])
    assert 0.0 < rho and divv > 0.0  # an expanding pair: the C/|div v| limit is what shrank the step
    assert "XSPH" not in error  # the pair runs without it


@pytest.mark.slow
@pytest.mark.parametrize("name", LONG)
def test_long_hard_case_stays_stable(tmp_path, name):
    row = stability.run_case(CASES[name], tmp_path / name)
    _assert_stable(CASES[name], row, tmp_path)


def test_suite_file_errors_name_the_case_and_key(tmp_path):
    bad = tmp_path / "suite.yaml"
    bad.write_text("cases:\n  a:\n    what: x\n    base: scenes/sod.yaml\n    energy_bound: 1\n"
                   "    check: pair_separates\n    colour: red\n")
    with pytest.raises(stability.SuiteError, match=r"stability case a: unknown key\(s\) \['colour'\]"):
        stability.load_suite(bad)
    bad.write_text("cases:\n  b:\n    what: x\n    base: scenes/sod.yaml\n    energy_bound: 1\n"
                   "    check: looks_fine\n")
    with pytest.raises(stability.SuiteError, match="check 'looks_fine' is unknown; allowed: .*ballistic"):
        stability.load_suite(bad)
    bad.write_text("cases:\n  c:\n    what: x\n    base: scenes/sod.yaml\n    scene: {}\n"
                   "    energy_bound: 1\n    check: none\n")
    with pytest.raises(stability.SuiteError, match="exactly one of `base`"):
        stability.load_suite(bad)
    with pytest.raises(stability.SuiteError, match="unknown stability case"):
        stability.run_suite(tmp_path / "out", SUITE, names=["no_such_case"])


def test_a_case_whose_scene_is_invalid_is_refused_with_the_key(tmp_path):
    case = stability.HardCase(name="x", what="x", energy_bound=1.0, check="none",
                              base="scenes/sod.yaml", overrides={"physics.kernel": "spline9"}, root=EXPERIMENTS)
    with pytest.raises(stability.SuiteError, match="physics.kernel: invalid value 'spline9'"):
        case.scene()
