"""The README's generated claims table (analysis/publish.py): copied from claims.csv, nothing else touched."""
import pandas as pd
import pytest

from lmcb.analysis import publish


def _claims(root, profile, verdicts):
    d = root / profile / "claims"
    d.mkdir(parents=True)
    pd.DataFrame({"claim": [f"C{i + 1}" for i in range(len(verdicts))], "verdict": verdicts,
                  "value": [0.5 + i for i in range(len(verdicts))], "statement": ["a claim"] * len(verdicts)}
                 ).to_csv(d / "claims.csv", index=False)


def test_publish_rewrites_only_the_marked_block(tmp_path):
    _claims(tmp_path, "quick", ["holds", "fails", "inconclusive"])
    _claims(tmp_path, "paper", ["holds", "inconclusive", "inconclusive"])
    readme = tmp_path / "README.md"
    readme.write_text(f"# Title\nbefore\n{publish.BEGIN}\nold text\n{publish.END}\nafter\n")
    publish.publish(readme, tmp_path, ["quick", "paper"])
    text = readme.read_text()
    assert text.startswith("# Title\nbefore\n" + publish.BEGIN) and text.endswith(publish.END + "\nafter\n")
    assert "old text" not in text
    assert "| C2 " in text and "**fails** (1.5)" in text and "**inconclusive** (1.5)" in text
    assert "`quick`: 1 fails, 1 holds, 1 inconclusive" in text
    publish.publish(readme, tmp_path, ["quick", "paper"])  # idempotent: one block, not two
    assert readme.read_text().count(publish.BEGIN) == 1


def test_publish_refuses_without_markers_or_table(tmp_path):
    readme = tmp_path / "README.md"
    readme.write_text("no markers\n")
    _claims(tmp_path, "quick", ["holds"])
    with pytest.raises(publish.PublishError, match="lacks the markers"):
        publish.publish(readme, tmp_path, ["quick"])
    assert readme.read_text() == "no markers\n"
    readme.write_text(f"{publish.BEGIN}\n{publish.END}\n")
    with pytest.raises(publish.PublishError, match="paper/claims/claims.csv does not exist"):
        publish.publish(readme, tmp_path, ["quick", "paper"])


def test_publish_names_the_code_versions_and_a_changed_time_integration(tmp_path):
    import json

    _claims(tmp_path, "paper", ["holds"])
    case = tmp_path / "paper" / "cubic-const-av-g1.1-inviscid"
    case.mkdir()
    (case / "record.json").write_text(json.dumps({
        "case_id": case.name, "code_version": "abc1234",
        "integration_changes": [{"key": "time.block_levels", "from": 0, "to": 3, "t": 64.2107, "step": 356512}],
        "legs": [{"code_version": "0123abc", "t": 0.0, "step": 0},
                 {"code_version": "abc1234", "t": 61.1, "step": 340000}]}))
    readme = tmp_path / "README.md"
    readme.write_text(f"{publish.BEGIN}\n{publish.END}\n")
    publish.publish(readme, tmp_path, ["paper"])
    text = readme.read_text()
    assert ("`paper` runs at abc1234 (1 cases); cubic-const-av-g1.1-inviscid was run with time.block_levels = 0 to "
            "t = 64.21, then 3; cubic-const-av-g1.1-inviscid legs at 0123abc from t = 0, abc1234 from t = 61.1") in text


def test_figure_gallery_shows_what_was_drawn_beside_the_papers_statement(tmp_path):
    """docs/figures.md's block: each figure with the paper's expectation, its PNG shrunk into the
    images folder (linked relative to the page) when the profile drew it, and why not otherwise."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    (tmp_path / "figures.yaml").write_text(
        "fig01:\n  family: xy_map\n  cases: [a-case, c-case]\n  caption: xy maps. (L1)\n  expect: '\"no disc\" (L2)'\n"
        "fig02:\n  family: rates\n  cases: [b-case]\n  caption: rates. (L3)\n  expect: null\n")
    drawn = tmp_path / "results" / "quick" / "figures"
    drawn.mkdir(parents=True)
    (tmp_path / "results" / "quick" / "a-case").mkdir()
    (tmp_path / "results" / "quick" / "a-case" / "profiles.nc").write_bytes(b"")  # a-case ran, c-case did not
    fig = plt.figure(figsize=(20, 10), dpi=100)  # 2000 x 1000 pixels
    fig.savefig(drawn / "fig01.png")
    plt.close(fig)
    page = tmp_path / "docs" / "figures.md"
    page.parent.mkdir()
    page.write_text("# Figures\n<!-- generated: figures begin -->\n<!-- generated: figures end -->\n")
    body = publish.figures_section(tmp_path / "figures.yaml", tmp_path / "results", "quick", page,
                                   tmp_path / "docs" / "images" / "figures")
    publish.replace_block(page, "figures", body)
    text = page.read_text()
    assert "1 of 2 figures drawn at the `quick` profile" in text and "from `results/quick/figures/`" in text
    assert "**Cases:** `a-case`, `c-case` (not run at `quick`)" in text and str(tmp_path / "results") not in text
    assert '**The paper:** "no disc" (L2)' in text and "![fig01 at the quick profile](images/figures/quick/fig01.png)" in text
    assert "### Fig. 2: rates. (L3)" in text and "_Not drawn at `quick`" in text and "**The paper:**" not in text.split("Fig. 2")[1]
    with Image.open(tmp_path / "docs" / "images" / "figures" / "quick" / "fig01.png") as im:
        assert max(im.size) == publish.GALLERY_SIDE and im.mode == "P"


def test_figure_gallery_refuses_a_profile_that_drew_nothing(tmp_path):
    """A profile without a figures folder (a typo, or nothing run) leaves the page as it was."""
    page = tmp_path / "figures.md"
    page.write_text("<!-- generated: figures begin -->\nkept\n<!-- generated: figures end -->\n")
    with pytest.raises(publish.PublishError, match="quik/figures does not exist"):
        publish.figures_section(tmp_path / "figures.yaml", tmp_path, "quik", page, tmp_path / "images")
    assert "kept" in page.read_text()


def test_measurements_say_which_cases_ran_and_which_were_restored(tmp_path):
    import json

    def case(name, wall, restored):
        return {"case": name, "status": "completed", "wall_s": wall, "compile_s": 100.0, "particle_steps": 1e6,
                "restored": restored}

    r = {"date": "2026-12-24T04:00:00", "commit": "abc123def456", "host": "vm", "cpus": 2,
         "commands": {"reproduce": {"returncode": 0, "wall_s": 1500.0}},
         "cases": [case("a", 9000.0, True), case("b", 4000.0, True)], "claims": {"C1": "holds", "C2": "inconclusive"}}
    (tmp_path / "reproduce.json").write_text(json.dumps(r))
    text = publish.measurements_section(tmp_path)
    assert "`make reproduce` 25 min" in text and "2 cases were restored from `results-of-record/`, none run." in text
    assert "9000" not in text and "judges 1 of the 2 claims" in text  # a restored case's time is not this run's
    r["cases"].append(case("c", 300.0, False))
    (tmp_path / "reproduce.json").write_text(json.dumps(r))
    text = publish.measurements_section(tmp_path)
    assert "2 cases were restored from `results-of-record/`." in text and "The 1 cases it ran took 300-300 s" in text
    with pytest.raises(publish.PublishError, match="bench_reproduce.py"):
        publish.measurements_section(tmp_path / "none")


def test_calibration_block_lists_the_stopped_runs_under_the_table(tmp_path):
    out = tmp_path / "calibration"
    out.mkdir()
    pd.DataFrame({"reading": ["spec", "half"], "targets_met": [4, 2],
                  "stopped": ["a at t = 50: grows; would take 4 h", "b at t = 40: falls\nc at t = 8: five times"]}
                 ).to_csv(out / "calibration_summary.csv", index=False)
    pd.DataFrame({"reading": ["spec"], "metric": ["nn_median"], "value": [5.0], "source": ["§3.1"]}
                 ).to_csv(out / "calibration.csv", index=False)
    text = publish.calibration_section(tmp_path)
    assert "- `spec`: a at t = 50: grows; would take 4 h\n- `half`: b at t = 40: falls\n- `half`: c at t = 8" in text
    assert "stopped" not in text.split("Runs stopped")[0] and "§3.1" not in text


def test_calibration_block_gives_each_runs_numbers_once(tmp_path):
    """With a runs table (calibration_runs.csv) the block shows it, and the per-run targets (the energy
    budget) are left to it rather than repeated as rows."""
    out = tmp_path / "calibration_numerics"
    out.mkdir()
    pd.DataFrame({"reading": ["closed"], "targets_met": [1], "t_reached": ["w1: 20"]}).to_csv(
        out / "calibration_summary.csv", index=False)
    pd.DataFrame({"reading": ["closed", "closed"], "metric": ["disc_n_ratio", "energy_error"], "value": [0.67, 0.0096],
                  "source": ["C1", "budget"]}).to_csv(out / "calibration.csv", index=False)
    text = publish.calibration_section(tmp_path, "calibration_numerics")
    assert "disc_n_ratio" in text and "energy_error" in text  # both rows without a runs table
    pd.DataFrame({"case": ["w1"], "closed: energy error": [0.0096]}).to_csv(out / "calibration_runs.csv", index=False)
    text = publish.calibration_section(tmp_path, "calibration_numerics")
    assert "closed: energy error" in text and "disc_n_ratio" in text and "energy_error" not in text
    assert "t_reached" not in text  # the runs table gives each run's t
    assert "--config calibration=experiments/calibration_numerics.yaml" in text
