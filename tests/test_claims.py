"""Claims C1-C14 (SPEC §11) on synthetic run directories whose answers are known."""
import json
import zlib

import numpy as np
import pytest

from lmcb.analysis import claims
from lmcb.analysis.reduce import case_axes_coords, reduce_run, write_dataset
from lmcb.study.grid import Grid
from test_reduce import keplerian_ring, write_run

from conftest import EXPERIMENTS, GRID_FILE

CLAIMS = claims.load_claims(EXPERIMENTS / "claims.yaml")


def make_case(root, case, n, radius=0.2, thickness=0.05, s=0.15, status="completed", times=(0.0, 1.0, 2.0),
              radius_growth=0.0, wall_s=2.0, particle_steps=10_000_000, rng=None, neighbours=None, energy_error=0.01):
    rng = rng or np.random.default_rng(zlib.crc32(case.encode()))  # not hash(): salted per process
    snaps = [(t, *keplerian_ring(n, radius + radius_growth * t, thickness, s, rng)) for t in times]
    run = root / "smoke" / case
    if neighbours is None:  # the paper's regimes (C14): Werf hundreds, compact kernels tens
        neighbours = 200 if case.startswith("erf") else 20
    write_run(run, snaps, case=case, status=status, neighbours=neighbours)
    rec = json.loads((run / "record.json").read_text())
    rec.update(wall_s=wall_s, particle_steps=particle_steps, compile_s=0.0)
    rec["health"]["energy_error"] = energy_error
    (run / "record.json").write_text(json.dumps(rec))
    ds = reduce_run(run, "smoke", case_axes_coords(Grid.load(GRID_FILE).parse(case)))
    write_dataset(ds, run / "profiles.nc")


def verdict(root, cid):
    return {v.claim_id: v for v in claims.evaluate(claims.CaseData(root, "smoke"), CLAIMS)}[cid]


def test_c1_holds_when_asph_forms_no_disc_and_is_inconclusive_when_a_case_failed(tmp_path):
    for k in ("cubic", "wendland_c2"):
        make_case(tmp_path, f"{k}-const-av-g1.1-inviscid", 800)
        make_case(tmp_path, f"{k}-asph-av-g1.1-inviscid", 50)  # 50 / 800 < 0.25
    v = verdict(tmp_path, "C1")
    assert v.verdict == "holds" and v.value == pytest.approx(50 / 800)
    make_case(tmp_path, "wendland_c2-asph-av-g1.1-inviscid", 400)  # 0.5: a disc after all
    assert verdict(tmp_path, "C1").verdict == "fails"
    make_case(tmp_path, "cubic-const-av-g1.1-inviscid", 800, status="failed")
    v = verdict(tmp_path, "C1")
    assert v.verdict == "inconclusive" and "failed" in v.reason


def test_c2_thickness_and_c5_radius_from_known_rings(tmp_path):
    for g in ("g1.1", "g1.01"):
        for k in ("cubic", "wendland_c2"):
            make_case(tmp_path, f"{k}-const-av-{g}-inviscid", 600, radius=0.3, thickness=0.1)
        make_case(tmp_path, f"erf-const-av-{g}-inviscid", 600, radius=0.3, thickness=0.05)
    v = verdict(tmp_path, "C2")
    assert v.verdict == "holds" and v.value == pytest.approx(0.5, rel=0.1)  # thickness 0.05 / 0.1
    assert verdict(tmp_path, "C5").verdict == "holds"  # radius 0.3 (95th percentile within 1 %)


def test_c3_spreading_rate_and_c4_torus_drift(tmp_path):
    times = (0.0, 1.0, 2.0, 3.0, 4.0, 5.0)
    for g in ("g1.1", "g1.01"):
        for k in ("cubic", "wendland_c2"):
            make_case(tmp_path, f"{k}-const-av-{g}-inviscid", 400, radius_growth=0.02, times=times)
        make_case(tmp_path, f"erf-const-av-{g}-inviscid", 400, radius_growth=0.005, times=times)
        make_case(tmp_path, f"erf-const-av-refine-{g}-inviscid", 400, radius=0.3, times=times)
        make_case(tmp_path, f"erf-const-eos_damping-refine-{g}-inviscid", 400, radius=0.15, times=times)
    v = verdict(tmp_path, "C3")
    assert v.verdict == "holds" and v.value == pytest.approx(0.005 - 0.02, abs=0.003)
    v = verdict(tmp_path, "C4")
    assert v.verdict == "holds" and v.value == pytest.approx(0.5, rel=0.05)
    # a torus that moves outwards by 0.04 per unit time: over the last third (t = 4-6) the peak
    # ranges over 0.18-0.26, a third of its radius, while the disc stays smaller than the av one; so
    # it does over the last third of the run cut at 3/4 (t = 3-4.5, the settled check): snapshots
    # every 0.5 keep that window wide enough (two snapshots a unit apart made it ~20 %, the threshold)
    times = tuple(np.arange(0.0, 6.25, 0.5))
    make_case(tmp_path, "erf-const-av-refine-g1.1-inviscid", 400, radius=0.32, times=times)
    make_case(tmp_path, "erf-const-eos_damping-refine-g1.1-inviscid", 400, radius=0.02, radius_growth=0.04, times=times)
    v = verdict(tmp_path, "C4")
    assert v.verdict == "fails" and v.value < 0.9, v.reason
    assert v.details["torus_peak_range"]["erf-const-eos_damping-refine-g1.1-inviscid"] == pytest.approx(0.36, abs=0.06)


def test_c7_cost_ratio_and_c8_c9(tmp_path):
    make_case(tmp_path, "erf-const-av-g1.1-inviscid", 400, wall_s=45.0)
    make_case(tmp_path, "cubic-const-av-g1.1-inviscid", 400, wall_s=10.0)
    v = verdict(tmp_path, "C7")
    assert v.verdict == "holds" and v.value == pytest.approx(4.5)
    make_case(tmp_path, "erf-const-av-g1.1-inviscid", 400, wall_s=10.0, particle_steps=1000)
    assert verdict(tmp_path, "C7").verdict == "inconclusive"  # too little work to time
    for case in ("cubic-const-av-g1.1-inviscid", "wendland_c2-const-av-g1.1-inviscid", "erf-const-av-refine-g1.1-inviscid",
                 "cubic-const-av-g1.01-inviscid", "wendland_c2-const-av-g1.01-inviscid"):
        make_case(tmp_path, case, 400, radius=0.1, s=0.15)
    assert verdict(tmp_path, "C8").verdict == "holds" and verdict(tmp_path, "C8").value == pytest.approx(0.15)
    assert verdict(tmp_path, "C9").verdict == "holds"  # Keplerian rings
    c9 = verdict(tmp_path, "C9")  # the least Keplerian case is shown, not the most (worst: largest)
    assert c9.value == pytest.approx(max(c9.details["values"].values()))
    make_case(tmp_path, "wendland_c2-const-av-g1.01-inviscid", 400, radius=0.1, s=0.5)
    assert verdict(tmp_path, "C8").verdict == "fails"


def test_werf_claims_are_inconclusive_when_werf_particles_barely_interact(tmp_path):
    # (4 pi / 3) (4 / 2)^3: the count of a uniform distribution at a spacing of 2h
    assert claims.WERF_MIN_NEIGHBOURS == pytest.approx(33.51, abs=0.01)
    for g in ("g1.1", "g1.01"):
        for k in ("cubic", "wendland_c2"):
            make_case(tmp_path, f"{k}-const-av-{g}-inviscid", 600, radius=0.3, thickness=0.1)
        make_case(tmp_path, f"erf-const-av-{g}-inviscid", 600, radius=0.3, thickness=0.05, neighbours=34)
    assert verdict(tmp_path, "C2").verdict == "holds"
    make_case(tmp_path, "erf-const-av-g1.01-inviscid", 600, radius=0.3, thickness=0.05, neighbours=7)
    v = verdict(tmp_path, "C2")
    assert v.verdict == "inconclusive" and "under-resolved, median 7 neighbours" in v.reason
    # the cost claim too: a Werf of 7 neighbours costs what its few pairs cost
    make_case(tmp_path, "erf-const-av-g1.1-inviscid", 400, wall_s=45.0, neighbours=7)
    make_case(tmp_path, "cubic-const-av-g1.1-inviscid", 400, wall_s=10.0)
    assert verdict(tmp_path, "C7").verdict == "inconclusive"
    # C14, whose metric is the neighbour count, still judges it
    for g in ("g1.1", "g1.01"):
        make_case(tmp_path, f"erf-const-av-refine-{g}-inviscid", 400, neighbours=7)
    v = verdict(tmp_path, "C14")
    assert v.verdict == "fails" and v.value == 7


def test_a_case_that_made_its_energy_judges_nothing_but_shows_its_value(tmp_path):
    """A case whose energy budget is off by more than the energy injected (the refinements' A.39 on the
    quick disc: 2.7) is no solution of its equations: its claims are inconclusive, with its number
    still shown; the same case within budget is judged. C14 (its own metric the neighbour count) too."""
    cases = ("cubic-const-av-g1.1-inviscid", "wendland_c2-const-av-g1.1-inviscid", "erf-const-av-refine-g1.1-inviscid",
             "cubic-const-av-g1.01-inviscid", "wendland_c2-const-av-g1.01-inviscid")
    for case in cases:
        make_case(tmp_path, case, 400, radius=0.1, s=0.15)
    assert verdict(tmp_path, "C8").verdict == "holds"
    make_case(tmp_path, cases[2], 400, radius=0.1, s=0.15, energy_error=2.7)
    v = verdict(tmp_path, "C8")
    assert v.verdict == "inconclusive" and v.value == pytest.approx(0.15, rel=0.1)
    assert v.reason == (f"{cases[2]}: energy budget off by 2.7 x the injected energy (> 1: the run made the "
                        "energy it holds)")
    make_case(tmp_path, cases[2], 400, radius=0.1, s=0.15, energy_error=0.99)  # within the bound: judged
    assert verdict(tmp_path, "C8").verdict == "holds"
    for g in ("g1.1", "g1.01"):
        make_case(tmp_path, f"erf-const-av-refine-{g}-inviscid", 400, energy_error=2.7)
    assert verdict(tmp_path, "C14").verdict == "inconclusive" and "energy budget" in verdict(tmp_path, "C14").reason


def test_claims_on_compact_discs_of_a_few_neighbours_are_inconclusive(tmp_path):
    # C2 compares Werf's disc thickness with W3's and W1's: it stands with compact discs at the
    # paper's tens of neighbours, not with one that has under half its 12
    for g in ("g1.1", "g1.01"):
        for k in ("cubic", "wendland_c2"):
            make_case(tmp_path, f"{k}-const-av-{g}-inviscid", 600, radius=0.3, thickness=0.1, neighbours=6)
        make_case(tmp_path, f"erf-const-av-{g}-inviscid", 600, radius=0.3, thickness=0.05)
    assert claims.COMPACT_MIN_NEIGHBOURS == 6.0
    assert verdict(tmp_path, "C2").verdict == "holds"  # 6 is enough
    make_case(tmp_path, "wendland_c2-const-av-g1.1-inviscid", 600, radius=0.3, thickness=0.1, neighbours=1)
    v = verdict(tmp_path, "C2")
    assert v.verdict == "inconclusive" and "wendland_c2-const-av-g1.1-inviscid: under-resolved, median 1" in v.reason


def test_every_claim_has_a_row_and_the_table_is_written(tmp_path):
    verdicts = claims.evaluate(claims.CaseData(tmp_path, "smoke"), CLAIMS)
    assert [v.claim_id for v in verdicts] == [f"C{k}" for k in range(1, 15)]
    assert all(v.verdict == "inconclusive" and "not run" in v.reason for v in verdicts)
    df = claims.write_claims(verdicts, tmp_path / "claims", "smoke")
    assert len(df) == 14 and (tmp_path / "claims" / "claims.html").stat().st_size > 0


def test_a_case_whose_integration_changed_is_named_under_the_table(tmp_path):
    case = "cubic-const-av-g1.1-inviscid"
    make_case(tmp_path, case, 400)
    data = claims.CaseData(tmp_path, "smoke")
    verdicts = claims.evaluate(data, CLAIMS)
    assert data.integration_note() == ""
    rec_path = tmp_path / "smoke" / case / "record.json"
    rec = json.loads(rec_path.read_text())
    rec["integration_changes"] = [{"key": "time.block_levels", "from": 0, "to": 3, "t": 64.2107, "step": 356512}]
    rec_path.write_text(json.dumps(rec))
    data = claims.CaseData(tmp_path, "smoke")
    verdicts = claims.evaluate(data, CLAIMS)
    note = data.integration_note()
    assert note == f"{case} was run with time.block_levels = 0 to t = 64.21, then 3."
    claims.write_claims(verdicts, tmp_path / "claims", "smoke", provenance=note)
    md = (tmp_path / "claims" / "claims.md").read_text()
    assert note in md
    assert f"< {claims.COMPACT_MIN_NEIGHBOURS:.0f} for a compact kernel" in md  # both guards are named
    assert note in (tmp_path / "claims" / "claims.html").read_text()


def test_a_claim_judged_case_by_case_shows_the_cases_it_has_while_inconclusive(tmp_path):
    """One paper-profile case alone (the must-show run): C5, C8 and C9 cannot be judged without the
    other cases, but their rows carry its numbers; a claim of pairs has none to show."""
    case = "cubic-const-av-g1.1-inviscid"
    make_case(tmp_path, case, 600, radius=0.3, s=0.15)
    c5, c8, c2 = verdict(tmp_path, "C5"), verdict(tmp_path, "C8"), verdict(tmp_path, "C2")
    assert c5.verdict == "inconclusive" and "wendland_c2-const-av-g1.1-inviscid: not run" in c5.reason
    assert c5.value == pytest.approx(0.3, rel=0.05) and list(c5.details["radii"]) == [case]
    assert c8.verdict == "inconclusive" and c8.value == pytest.approx(0.15, rel=0.1)
    assert c2.verdict == "inconclusive" and np.isnan(c2.value)
    make_case(tmp_path, case, 600, radius=0.3, s=0.15, neighbours=4)  # the paper profile's W3 disc: too coarse
    c5 = verdict(tmp_path, "C5")
    assert c5.verdict == "inconclusive" and c5.value == pytest.approx(0.3, rel=0.05)
    assert c5.reason.startswith(f"{case}: under-resolved, median 4 neighbours")


def test_a_claim_of_pairs_shows_its_ratio_while_a_case_is_too_coarse_to_judge(tmp_path):
    """C11 over two ASPH/const pairs: with a compact disc under the neighbour guard the verdict is
    inconclusive, but the ratio is still computed from the cases (radii 0.2 / 0.3); a failed case
    leaves no value to show."""
    for k in ("cubic", "wendland_c2"):
        make_case(tmp_path, f"{k}-asph-av-g1.01-inviscid", 600, radius=0.2)
        make_case(tmp_path, f"{k}-const-av-g1.01-inviscid", 600, radius=0.3,
                  neighbours=4 if k == "cubic" else None)
    v = verdict(tmp_path, "C11")
    assert v.verdict == "inconclusive" and "under-resolved, median 4 neighbours" in v.reason
    assert v.value == pytest.approx(0.2 / 0.3, rel=0.1) and len(v.details["ratios"]) == 2
    make_case(tmp_path, "cubic-const-av-g1.01-inviscid", 600, radius=0.3, status="failed")
    v = verdict(tmp_path, "C11")
    assert v.verdict == "inconclusive" and np.isnan(v.value)


def test_the_claims_file_names_registered_metrics_and_case_ids():
    """experiments/claims.yaml: the fourteen claims of SPEC §11 in order, each naming a registered
    metric and cases of the grid's paper selection."""
    from lmcb.study.grid import Grid

    assert list(CLAIMS) == [f"C{k}" for k in range(1, 15)]
    assert {c["metric"] for c in CLAIMS.values()} <= set(claims.METRICS)
    paper = set(Grid.load(GRID_FILE).cases("paper"))
    for cid, claim in CLAIMS.items():
        assert set(claims._named_cases(claim)) <= paper, cid


def test_a_new_claim_is_an_entry_of_the_claims_file(tmp_path):
    """A claim added as data alone (a registered metric, new cases and threshold) is judged like the others."""
    make_case(tmp_path, "gauss-const-av-g1.1-inviscid", 600, radius=0.2)
    make_case(tmp_path, "cubic-const-av-g1.1-inviscid", 600, radius=0.3)
    path = tmp_path / "claims.yaml"
    path.write_text("X1:\n  statement: Gaussian discs are smaller\n  metric: ratio\n  measures: disc radius WG / W3\n"
                    "  quantity: disc_radius\n  pairs: [[gauss-const-av-g1.1-inviscid, cubic-const-av-g1.1-inviscid]]\n"
                    "  below: 0.9\n  reason: by 10 %\n  figures: []\n")
    (v,) = claims.evaluate(claims.CaseData(tmp_path, "smoke"), claims.load_claims(path))
    assert (v.claim_id, v.verdict, v.threshold) == ("X1", "holds", "< 0.9")
    assert v.value == pytest.approx(0.2 / 0.3, rel=0.1)


@pytest.mark.parametrize("text, message", [
    ("X1:\n  statement: s\n  metric: nope\n  measures: m\n  reason: r\n  figures: []\n", "metric 'nope' is not registered"),
    ("X1:\n  statement: s\n  metric: ratio\n  reason: r\n  figures: []\n", "claim X1: missing measures"),
    ("X1:\n  statement: s\n  metric: range\n  measures: m\n  reason: r\n  figures: []\n  cases: [cubic-av]\n",
     "claim X1: case id 'cubic-av' does not read as"),
    ("X1:\n  statement: s\n  metric: range\n  measures: m\n  reason: r\n  figures: []\n  worst: biggest\n",
     "claim X1: worst 'biggest'; allowed: outside, from_centre, largest"),
])
def test_a_claims_file_error_names_the_claim(tmp_path, text, message):
    path = tmp_path / "claims.yaml"
    path.write_text(text)
    with pytest.raises(claims.ClaimsError, match=message):
        claims.load_claims(path)


def test_a_ratio_claim_shows_the_pair_that_decides(tmp_path):
    """C11 (ASPH / const radius < 0.9, every pair): W3's 0.5 passes far from 1, W1's 1.0 fails near
    it; the value shown is W1's, the one that fails (the farthest from 1 would be W3's)."""
    for k, asph_radius in (("cubic", 0.15), ("wendland_c2", 0.3)):
        make_case(tmp_path, f"{k}-const-av-g1.01-inviscid", 600, radius=0.3)
        make_case(tmp_path, f"{k}-asph-av-g1.01-inviscid", 600, radius=asph_radius)
    v = verdict(tmp_path, "C11")
    assert v.verdict == "fails" and v.value == pytest.approx(1.0, rel=0.02)
    make_case(tmp_path, "wendland_c2-asph-av-g1.01-inviscid", 600, radius=0.24)  # 0.8: both pass
    v = verdict(tmp_path, "C11")
    assert v.verdict == "holds" and v.value == pytest.approx(0.8, rel=0.02)  # the nearest to 0.9


def test_disc_change_names_the_claims_disc_that_still_changed_most_at_the_end(tmp_path):
    """A ring growing 0.2 -> 0.28 over t = 0..4 changes R95 by 0.28 / 0.26 - 1 = +7.7 % over the last quarter
    (t = 3..4); a steady ring by 0 (within the sampling of 600 particles): the growing one is named."""
    times = (0.0, 1.0, 2.0, 3.0, 4.0)
    make_case(tmp_path, "cubic-const-av-g1.1-inviscid", 600, times=times)
    make_case(tmp_path, "cubic-asph-av-g1.1-inviscid", 600, times=times, radius_growth=0.02)
    data = claims.CaseData(tmp_path, "smoke")
    text = claims.settling(data, ["cubic-const-av-g1.1-inviscid", "cubic-asph-av-g1.1-inviscid"])
    assert text.startswith("R95 +8%, N +0% over t = 3-4 (cubic-asph-av-g1.1-inviscid)"), text
    assert claims.settling(data, ["wendland_c2-const-av-g1.1-inviscid"]) == ""  # not run: nothing to say
    verdicts = claims.evaluate(data, CLAIMS)
    settled = {v.claim_id: claims.settling(data, v.cases) for v in verdicts}
    df = claims.write_claims(verdicts, tmp_path / "claims", "smoke", settled=settled)
    row = df.set_index("claim").loc["C1"]
    assert row["disc_change"] == text and "disc_change: the largest change" in (tmp_path / "claims" / "claims.md").read_text()
    assert "Still changing at the end: R95 +8%" in (tmp_path / "claims" / "claims.html").read_text()


def test_a_verdict_that_differs_at_three_quarters_of_the_run_is_not_settled(tmp_path):
    """C11 (ASPH / const radius < 0.9 for W3 and W1): W1's ASPH ring grows 0.2 -> 0.28 over t = 0..4 beside
    a steady constant-h ring of 0.3, so the ratio is 0.87 at t = 3 (holds) and 0.93 at t = 4 (fails):
    inconclusive, both verdicts named. Steady rings keep their verdict (fails at both times)."""
    times = (0.0, 1.0, 2.0, 3.0, 4.0)
    for k in ("cubic", "wendland_c2"):
        make_case(tmp_path, f"{k}-const-av-g1.01-inviscid", 600, radius=0.3, times=times)
    make_case(tmp_path, "cubic-asph-av-g1.01-inviscid", 600, radius=0.15, times=times)
    make_case(tmp_path, "wendland_c2-asph-av-g1.01-inviscid", 600, radius=0.2, radius_growth=0.02, times=times)
    data = claims.CaseData(tmp_path, "smoke")
    now = claims.METRICS["ratio"](data, CLAIMS["C11"])
    before = claims.METRICS["ratio"](claims.EarlierData(data, claims.SETTLED_AT), CLAIMS["C11"])
    assert (now.verdict, before.verdict) == ("fails", "holds")
    assert now.value == pytest.approx(0.28 / 0.3, rel=0.03) and before.value == pytest.approx(0.26 / 0.3, rel=0.03)
    v = verdict(tmp_path, "C11")
    assert v.verdict == "inconclusive" and v.value == now.value
    assert v.reason.startswith("not settled: holds (0.8") and "fails (0.9" in v.reason and "0.75 of the run" in v.reason
    make_case(tmp_path, "wendland_c2-asph-av-g1.01-inviscid", 600, radius=0.3, times=times)  # steady: fails throughout
    assert verdict(tmp_path, "C11").verdict == "fails"
