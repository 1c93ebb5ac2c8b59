"""Results of record (lmcb.study.record): add, check, restore, and the shipped record itself."""
import json
import subprocess
import sys

import pytest

from lmcb.study import record

from conftest import ROOT


def _run_dir(path, status="completed"):
    path.mkdir(parents=True)
    for f in ("profiles.nc", "rates.csv", "scene.yaml"):
        (path / f).write_text(f"{f} of {path.name}\n")
    (path / "record.json").write_text(json.dumps({
        "case_id": path.name, "status": status, "code_version": "0.1.0+gabc", "host": "h1", "t_end": 100.0,
        "wall_s": 60.0, "legs": [{"code_version": "0.1.0+gabc", "host": "h1", "started": "2026-12-18T00:00:00"},
                                 {"code_version": "0.1.0+gdef", "host": "h2", "started": "2026-12-18T01:00:00"}]}))
    (path / "snapshots").mkdir()
    return path


def test_add_check_restore_round_trip(tmp_path):
    root = tmp_path / "ror"
    entry = record.add(_run_dir(tmp_path / "runs" / "c1"), "paper/c1", root)
    assert entry["code_versions"] == ["0.1.0+gabc", "0.1.0+gdef"] and entry["hosts"] == ["h1", "h2"]
    assert sorted(p.name for p in (root / "paper" / "c1").iterdir()) == sorted(record.FILES)  # no snapshots
    assert record.check(root) == [] and record.recorded(root, "paper") == ["c1"]
    record.restore(root, "paper/c1", tmp_path / "results" / "paper" / "c1")
    assert (tmp_path / "results" / "paper" / "c1" / "rates.csv").read_text() == "rates.csv of c1\n"
    # a changed file no longer checks, and is not restored
    (root / "paper" / "c1" / "rates.csv").write_text("edited\n")
    assert record.check(root) == ["paper/c1/rates.csv: sha256 differs from the manifest"]
    with pytest.raises(record.RecordError, match="sha256 differs"):
        record.restore(root, "paper/c1", tmp_path / "elsewhere")
    # re-adding replaces the entry
    record.add(tmp_path / "runs" / "c1", "paper/c1", root)
    assert record.check(root) == []
    # a folder the manifest does not list is reported
    _run_dir(root / "paper" / "stray")
    assert record.check(root) == ["paper/stray: not in manifest.json"]


def test_refusals(tmp_path):
    root = tmp_path / "ror"
    with pytest.raises(record.RecordError, match="only a completed run"):
        record.add(_run_dir(tmp_path / "failed", status="failed"), "paper/failed", root)
    with pytest.raises(record.RecordError, match="no profiles.nc"):
        d = _run_dir(tmp_path / "unreduced")
        (d / "profiles.nc").unlink()
        record.add(d, "paper/unreduced", root)
    for bad in ("../x", "/abs", "paper/../../x", ""):
        with pytest.raises(record.RecordError, match="relative folder name"):
            record.add(tmp_path / "failed", bad, root)
    with pytest.raises(record.RecordError, match="not in"):
        record.restore(root, "paper/none", tmp_path / "x")
    assert not root.exists()


def test_the_shipped_record_checks():
    """Every file of results-of-record/ is there with the sha256 its manifest gives."""
    res = subprocess.run([sys.executable, "-m", "lmcb.cli", "record", "check", "--root", str(ROOT / "results-of-record")],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr
    assert "every file checks" in res.stdout


def test_a_record_restores_only_the_scene_it_ran(tmp_path):
    """A case edited since it was recorded is rerun: its record ran another scene."""
    from lmcb.study.grid import Grid

    grid = Grid.load(ROOT / "experiments" / "grid.yaml")
    case = "cubic-const-av-g1.1-inviscid"
    scene = grid.scene_yaml(case, "quick")
    run = tmp_path / "runs" / case
    _run_dir(run)
    (run / "scene.yaml").write_text(scene)
    root = tmp_path / "ror"
    record.add(run, f"quick/{case}", root)
    assert record.ran_scene(root, f"quick/{case}", scene)
    # the same scene written in another key order is the same scene
    import yaml
    reordered = yaml.safe_dump(dict(reversed(list(yaml.safe_load(scene).items()))))
    assert record.ran_scene(root, f"quick/{case}", reordered)
    # the paper profile's scene of that case (other h and delta), or an unrecorded case, is not
    assert not record.ran_scene(root, f"quick/{case}", grid.scene_yaml(case, "paper"))
    assert not record.ran_scene(root, "quick/cubic-asph-av-g1.1-inviscid", scene)
    # a record written before a key with a default existed (so without it), or with another
    # description, ran the same scene; a changed value is another scene
    ran = yaml.safe_load(scene)
    ran["description"] = "recorded elsewhere"
    default = ran["injection"].pop("velocity")
    assert default == "radial"  # the schema's default, which today's resolution fills back in
    (root / "quick" / case / "scene.yaml").write_text(yaml.safe_dump(ran))
    assert record.ran_scene(root, f"quick/{case}", scene)
    ran["injection"]["velocity"] = "axial"
    (root / "quick" / case / "scene.yaml").write_text(yaml.safe_dump(ran))
    assert not record.ran_scene(root, f"quick/{case}", scene)
    (root / "quick" / case / "scene.yaml").write_text("not: [a scene\n")
    assert not record.ran_scene(root, f"quick/{case}", scene)


def test_every_shipped_record_is_the_run_its_workflow_asks_for_today():
    """Each run of record still ran the scene the workflow would run for it (the quick selection's
    cases, every calibration study's readings): an edit of the grid, a profile, the base scene or a
    schema default that turns records stale would make `make reproduce` rerun them for hours; it must
    be deliberate (rerun and re-record, or pin the old keys, as experiments/calibration.yaml does)."""
    from lmcb.engine import scene as scene_mod
    from lmcb.study import calibration as cal
    from lmcb.study.grid import Grid

    root = ROOT / "results-of-record"
    grid = Grid.load(ROOT / "experiments" / "grid.yaml")
    wanted = {f"quick/{c}": grid.scene_yaml(c, "quick") for c in grid.cases("quick")}
    for path in sorted((ROOT / "experiments").glob("calibration*.yaml")):
        spec, name = cal.load(path), cal.study_name(path)
        for reading, case in cal.runs(spec):
            wanted[f"{name}/{reading}/{case}"] = scene_mod.dump(cal.reading_scene(grid, spec, reading, case))
    shipped = set(record.read_manifest(root)["runs"])
    stale = sorted(n for n, y in wanted.items() if n in shipped and not record.ran_scene(root, n, y))
    assert not stale, f"records whose scene the workflow no longer runs: {stale}"
    assert len(set(wanted) & shipped) >= 28  # 18 quick cases, 4 + 6 calibration runs
