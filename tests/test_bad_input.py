"""Careless and hostile input (issue 26): every refusal is one line on stderr with exit status 2,
names what is wrong, and leaves the file system as it was (or writes exactly what was asked).

The command line runs in this process (``lmcb.cli.main``), which keeps ~50 cases to seconds; the
process-level behaviour (kill -9, two writers, a full disk, no traceback from a real process) is
tests/test_run_dir.py's. Classes: output directories (dangerous paths, what they hold, the lock),
commands whose output is one of their inputs, resource bounds, YAML (duplicate keys, alias bombs,
binary files), non-finite numbers, checkpoints damaged inside their data, and errors of the
command line itself (usage, OS errors, internal errors, --debug).
"""
from __future__ import annotations

import json
import logging
import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from lmcb.cli import EXIT_CONFIG, EXIT_INTERNAL, main
from lmcb.engine import checkpoint, limits
from lmcb.engine.rundir import LOCK
from lmcb.engine.run import run_scene
from lmcb.engine.snapshots import list_snapshots, read_snapshot

from conftest import ROOT, SCENES

SOD = SCENES / "sod.yaml"
TINY = ["--set", "initial_conditions.n_per_length=50", "--set", "time.t_end=0.01"]
SEDOV_SMALL = [("initial_conditions.n_side", 16), ("time.t_end", 0.02), ("output.dt_snapshot", 0.005),
               ("output.dt_rates", 0.0025)]
LOG_LINE = re.compile(r"^\d\d:\d\d:\d\d lmcb[.\w]* (INFO|DEBUG|WARNING) ")


@pytest.fixture
def cli(capsys):
    """``lmcb ARGS`` in this process: (exit status, stdout, the error lines of stderr). Log lines of
    level INFO/WARNING are left out of the error lines (a run logs its progress on stderr)."""

    def run(*args):
        logging.root.handlers.clear()  # basicConfig binds the handler to this test's stderr
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:  # argparse's usage errors (lmcb.cli.Parser: one line, status 2)
            code = exc.code
        finally:
            logging.root.handlers.clear()
        out, err = capsys.readouterr()
        assert "Traceback" not in err, err
        errors = [line for line in err.splitlines() if line.strip() and not LOG_LINE.match(line)]
        return code, out, errors

    return run


def refused(result, *fragments):
    """Exit status 2 and exactly one error line holding every fragment; returns the line."""
    code, _, errors = result
    assert code == EXIT_CONFIG, (code, errors)
    assert len(errors) == 1, errors
    for fragment in fragments:
        assert fragment in errors[0], (fragment, errors[0])
    return errors[0]


def tree(path: Path) -> dict:
    """Every file and folder under ``path`` with its size and modification time."""
    path = Path(path)
    if not path.exists():
        return {}
    return {str(p.relative_to(path)): (p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(path.rglob("*"))}


@pytest.fixture(scope="module")
def completed(tmp_path_factory) -> Path:
    """A completed tiny Sod run (copy it before changing it)."""
    out = tmp_path_factory.mktemp("runs") / "sod"
    record = run_scene(SOD, out, overrides=[("initial_conditions.n_per_length", 50), ("time.t_end", 0.01)])
    assert record["status"] == "completed"
    return out


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory) -> Path:
    """A Sedov run stopped after 9 steps (both checkpoints present) and the same run uninterrupted."""
    base = tmp_path_factory.mktemp("sedov")
    whole = run_scene(SCENES / "sedov.yaml", base / "whole", overrides=SEDOV_SMALL)
    assert whole["status"] == "completed"
    first = run_scene(SCENES / "sedov.yaml", base / "split", overrides=SEDOV_SMALL, stop_after_steps=9)
    assert first["status"] == "interrupted" and (base / "split" / checkpoint.PREVIOUS).exists()
    return base


def copy_run(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


# -- output directories: dangerous paths -----------------------------------------------------

@pytest.mark.parametrize("out, fragment", [
    ("", "empty path"),
    ("/", "file system's root"),
    ("~", "home directory"),
    ("ROOT", "root of a repository"),
    ("FILE", "is a file, not a directory"),
])
def test_dangerous_output_paths_are_refused(cli, tmp_path, out, fragment):
    a_file = tmp_path / "a_file.txt"
    a_file.write_text("keep me\n")
    out = {"~": str(Path.home()), "ROOT": str(ROOT), "FILE": str(a_file)}.get(out, out)
    before_home, before_root = set(os.listdir(Path.home())), set(os.listdir(ROOT))
    refused(cli("run", SOD, "--out", out, *TINY), fragment)
    assert set(os.listdir(Path.home())) == before_home and set(os.listdir(ROOT)) == before_root
    assert a_file.read_text() == "keep me\n"


def test_dangerous_paths_are_refused_even_with_force(cli):
    before = set(os.listdir(ROOT))
    refused(cli("run", SOD, "--out", ROOT, "--force", *TINY), "root of a repository")
    assert set(os.listdir(ROOT)) == before


def test_output_under_a_file_is_refused(cli, tmp_path):
    (tmp_path / "f").write_text("x")
    refused(cli("run", SOD, "--out", tmp_path / "f" / "run", *TINY), "f")
    assert (tmp_path / "f").read_text() == "x"


# -- output directories: what they hold --------------------------------------------------------

def test_a_completed_run_is_not_overwritten(cli, completed, tmp_path):
    run = copy_run(completed, tmp_path / "run")
    before = tree(run)
    line = refused(cli("run", SOD, "--out", run, *TINY), "already holds a completed run", "--force")
    assert "snapshots" in line and "record.json" in line
    assert tree(run) == before


def test_a_completed_run_with_other_settings_is_not_overwritten_either(cli, completed, tmp_path):
    run = copy_run(completed, tmp_path / "run")
    before = tree(run)
    refused(cli("run", SOD, "--out", run, *TINY, "--set", "physics.av.alpha=0.5"), "already holds a completed run")
    assert tree(run) == before


def test_force_replaces_a_completed_run_and_says_what(cli, completed, tmp_path):
    run = copy_run(completed, tmp_path / "run")
    (run / "notes.txt").write_text("mine\n")
    old_record = json.loads((run / "record.json").read_text())
    code, out, errors = cli("run", SOD, "--out", run, *TINY, "--set", "physics.av.alpha=0.5", "--force")
    assert code == 0, errors
    (line,) = errors
    assert line.startswith("lmcb run: --force: replacing the completed run in") and "2 snapshots" in line
    assert "1 other file kept (notes.txt)" in line
    record = json.loads((run / "record.json").read_text())
    assert record["status"] == "completed" and record["config"]["physics"]["av"]["alpha"] == 0.5
    assert record["started"] != old_record["started"] or record["config"] != old_record["config"]
    assert (run / "notes.txt").read_text() == "mine\n"


def test_a_folder_of_other_files_is_refused_and_not_written(cli, tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "thesis.tex").write_text("\\begin{document}\n")
    (folder / "rates.csv.bak").write_text("1,2\n")
    before = tree(folder)
    refused(cli("run", SOD, "--out", folder, *TINY), "holds files that are not a run's", "thesis.tex", "--force")
    assert tree(folder) == before  # not even a lock file


def test_force_writes_into_a_folder_of_other_files_and_keeps_them(cli, tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "thesis.tex").write_text("text\n")
    (folder / "draft.tmp").write_text("not a run's temporary\n")
    code, _, errors = cli("run", SOD, "--out", folder, *TINY, "--force")
    assert code == 0, errors
    assert errors == [f"lmcb run: --force: writing the run into {folder}; 2 other files kept (draft.tmp, thesis.tex)"]
    assert (folder / "thesis.tex").read_text() == "text\n" and (folder / "draft.tmp").exists()
    assert json.loads((folder / "record.json").read_text())["status"] == "completed"


def test_a_stray_file_among_the_snapshots_counts_as_foreign(cli, tmp_path):
    folder = tmp_path / "x"
    (folder / "snapshots").mkdir(parents=True)
    (folder / "snapshots" / "figure.png").write_bytes(b"\x89PNG")
    before = tree(folder)
    refused(cli("run", SOD, "--out", folder, *TINY), "snapshots/figure.png")
    assert tree(folder) == before


def test_an_interrupted_run_is_refused_without_resume(cli, interrupted, tmp_path):
    run = copy_run(interrupted / "split", tmp_path / "run")
    before = tree(run)
    refused(cli("run", SCENES / "sedov.yaml", "--out", run, *[f"--set={k}={v}" for k, v in SEDOV_SMALL]),
            "already holds a interrupted run", "--resume to continue it")
    assert tree(run) == before


def test_resume_into_a_folder_of_other_files_is_refused(cli, tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    (folder / "data.h5").write_bytes(b"\x89HDF")
    before = tree(folder)
    refused(cli("run", SOD, "--out", folder, *TINY, "--resume"), "nothing to resume", "data.h5")
    assert tree(folder) == before


def test_resume_of_a_completed_run_without_checkpoints_is_refused(cli, completed, tmp_path):
    run = copy_run(completed, tmp_path / "run")
    for name in (checkpoint.CURRENT, checkpoint.PREVIOUS):
        (run / name).unlink()
    before = tree(run)
    refused(cli("run", SOD, "--out", run, *TINY, "--resume"), "completed run but no checkpoint")
    assert tree(run) == before


def test_resume_of_another_scenes_run_without_checkpoints_is_refused(cli, completed, tmp_path):
    run = copy_run(completed, tmp_path / "run")
    for name in (checkpoint.CURRENT, checkpoint.PREVIOUS, "record.json", ".last_record.json"):
        (run / name).unlink()
    before = tree(run)
    refused(cli("run", SOD, "--out", run, *TINY, "--set", "physics.gamma=1.2", "--resume"),
            "run of another scene")
    assert tree(run) == before


def test_resume_of_a_run_killed_before_its_first_checkpoint_starts_afresh(cli, tmp_path):
    run = tmp_path / "run"
    (run / "snapshots").mkdir(parents=True)
    scene_yaml = subprocess.run([sys.executable, "-c", "import sys; from lmcb.engine.scene import load_scene, dump; "
                                 "sys.stdout.write(dump(load_scene(sys.argv[1], sys.argv[2:])))", str(SOD),
                                 "initial_conditions.n_per_length=50", "time.t_end=0.01"],
                                capture_output=True, text=True, check=True).stdout
    (run / "scene.yaml").write_text(scene_yaml)
    (run / "snapshots" / "snap_00000.h5.tmp-4242-deadbeef").write_bytes(b"half")
    code, _, errors = cli("run", SOD, "--out", run, *TINY, "--resume")
    assert code == 0, errors
    assert json.loads((run / "record.json").read_text())["status"] == "completed"
    assert not list(run.rglob("*.tmp-*"))  # the killed run's temporary was removed


def test_temporaries_of_a_crashed_run_are_removed_at_the_next_start(cli, interrupted, tmp_path):
    run = copy_run(interrupted / "split", tmp_path / "run")
    stale = [".record.json.tmp-4242", ".checkpoint.h5.tmp-4242", "..last_record.json.tmp-7", "rates.csv.tmp",
             "snapshots/snap_00003.h5.tmp-4242-0badf00d"]
    for name in stale:
        (run / name).write_bytes(b"half a file")
    code, _, errors = cli("run", SCENES / "sedov.yaml", "--out", run, "--resume",
                          *[f"--set={k}={v}" for k, v in SEDOV_SMALL])
    assert code == 0, errors
    assert not any((run / name).exists() for name in stale)
    assert json.loads((run / "record.json").read_text())["status"] == "completed"
    _same_snapshots(interrupted / "whole", run)


def test_the_pipeline_mode_runs_in_a_directory_the_pipeline_made(cli, tmp_path):
    """workflow/rules/common.smk: Snakemake makes the directory, writes case.yaml, run.log and
    history.log into it, then runs ``lmcb run case.yaml --out DIR --resume-if-same --failure-ok``."""
    run = tmp_path / "results" / "smoke" / "case"
    run.mkdir(parents=True)
    shutil.copy(SOD, run / "case.yaml")
    (run / "run.log").write_text("")
    (run / "history.log").write_text("=== earlier leg\n")
    for _ in range(2):  # and again: the pipeline reruns a finished case from the start
        code, _, errors = cli("run", run / "case.yaml", "--out", run, *TINY, "--resume-if-same", "--failure-ok")
        assert code == 0 and errors == [], errors
    assert (run / "history.log").read_text() == "=== earlier leg\n"
    assert json.loads((run / "record.json").read_text())["status"] == "completed"


def test_force_and_resume_exclude_each_other(cli, tmp_path):
    refused(cli("run", SOD, "--out", tmp_path / "x", "--resume", "--force"), "not allowed with argument")
    assert not (tmp_path / "x").exists()


def test_a_read_only_directory_is_refused_in_one_line(cli, tmp_path):
    if os.geteuid() != 0:
        pytest.skip("needs root to mount a read-only tmpfs (root ignores file permissions otherwise)")
    mnt = tmp_path / "ro"
    mnt.mkdir()
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64m,ro", "tmpfs", str(mnt)]).returncode:
        pytest.skip("cannot mount a tmpfs here")
    try:
        refused(cli("run", SOD, "--out", mnt, *TINY), "cannot write in", "Read-only file system")
        refused(cli("run", SOD, "--out", mnt / "sub", *TINY), "cannot create the output directory")
    finally:
        subprocess.run(["umount", str(mnt)], check=True)


# -- the lock ----------------------------------------------------------------------------------

def test_a_directory_locked_by_a_live_run_is_refused_naming_it(cli, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", f"""
import fcntl, json, os, socket, sys, time
fd = os.open({str(run / LOCK)!r}, os.O_RDWR | os.O_CREAT)
fcntl.flock(fd, fcntl.LOCK_EX)
os.write(fd, json.dumps({{"pid": os.getpid(), "host": socket.gethostname(), "case_id": "other"}}).encode())
print("locked", flush=True)
time.sleep(120)
"""], stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        before = tree(run)
        for flags in ((), ("--force",), ("--resume-if-same",)):
            refused(cli("run", SOD, "--out", run, *TINY, *flags), "is in use by another run",
                    f"pid {holder.pid} on host {socket.gethostname()}")
        assert tree(run) == before
    finally:
        holder.kill()
        holder.wait()
    # The holder is gone (killed): the kernel dropped its lock, and a run takes the directory over.
    code, _, errors = cli("run", SOD, "--out", run, *TINY)
    assert code == 0, errors
    assert json.loads((run / LOCK).read_text())["pid"] == os.getpid()


def test_a_stale_lock_file_of_a_dead_run_locks_nothing(cli, tmp_path):
    run = tmp_path / "run"
    run.mkdir()
    (run / LOCK).write_text(json.dumps({"pid": 999999, "host": "elsewhere", "started": "yesterday"}))
    code, _, errors = cli("run", SOD, "--out", run, *TINY)
    assert code == 0, errors
    info = json.loads((run / LOCK).read_text())
    assert info["pid"] == os.getpid() and info["host"] == socket.gethostname() and info["case_id"] == "sod"


# -- commands whose output is one of their inputs --------------------------------------------

@pytest.mark.parametrize("command", [
    ("export", "{snap}", "--out", "{snap}"),
    ("export", "{snap}", "--out", "{run}/record.json"),
    ("reduce", "{run}", "--out", "{run}/record.json"),
    ("reduce", "{run}", "--out", "{run}/rates.csv"),
    ("reduce", "{run}", "--out", "{snap}"),
    ("reduce", "{run}", "--out", "{run}"),
    ("combine", "{run}/a.nc", "{run}/b.nc", "--out", "{run}/b.nc"),
    ("figure", "fig01", "--datasets", "{run}/a.nc", "--out", "{run}/a.nc"),
])
def test_commands_refuse_to_write_over_their_inputs(cli, completed, tmp_path, command):
    run = copy_run(completed, tmp_path / "run")
    (run / "a.nc").write_bytes(b"CDF\x01")
    (run / "b.nc").write_bytes(b"CDF\x01")
    snap = list_snapshots(run)[0]
    before = tree(run)
    refused(cli(*[a.format(run=run, snap=snap) for a in command]), f"lmcb {command[0]}: --out")
    assert tree(run) == before


# -- resource bounds ---------------------------------------------------------------------------

@pytest.mark.parametrize("override, key", [
    ("output.dt_snapshot=1e-300", "output.dt_snapshot: 1e-300 implies"),
    ("output.dt_rates=1e-12", "output.dt_rates: 1e-12 implies"),
    ("time.t_end=1e300", "output.dt_snapshot: 0.05 implies"),
    ("initial_conditions.n_per_length=10000000000", "initial_conditions.n_per_length: the initial conditions hold"),
])
def test_scenes_beyond_the_bounds_are_refused_by_key(cli, tmp_path, override, key):
    t0 = time.perf_counter()
    line = refused(cli("run", SOD, "--out", tmp_path / "x", "--set", override), key, "--allow-large")
    assert "lmcb.engine.limits.MAX_" in line
    assert time.perf_counter() - t0 < 10
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("scene, sets, key", [
    ("sedov.yaml", ["initial_conditions.n_side=100000"], "initial_conditions.n_side"),
    ("blob.yaml", ["initial_conditions.n=1000000000000"], "initial_conditions.n"),
    ("ring.yaml", ["initial_conditions.spacing=1e-7"], "initial_conditions.spacing"),
    ("lmcb.yaml", ["injection.delta=1e-7", "injection.h=1e-7"], "injection.delta"),
    ("sedov.yaml", ["initial_conditions.n_side=150", "output.dt_snapshot=4e-5"], "output.dt_snapshot"),  # disk
])
def test_particle_memory_injection_sites_and_disk_are_bounded(cli, tmp_path, scene, sets, key):
    args = [a for s in sets for a in ("--set", s)]
    refused(cli("run", SCENES / scene, "--out", tmp_path / "x", *args), key + ":", "--allow-large")
    assert not (tmp_path / "x").exists()


def test_a_run_needing_more_disk_than_is_free_is_refused(cli, tmp_path, monkeypatch):
    monkeypatch.setattr(limits, "_free_bytes", lambda out: 1000.0)
    refused(cli("run", SOD, "--out", tmp_path / "x", *TINY), "free where", "--allow-large")
    assert not (tmp_path / "x").exists()


def test_allow_large_runs_a_scene_beyond_a_bound(cli, tmp_path, monkeypatch):
    monkeypatch.setattr(limits, "MAX_SNAPSHOTS", 1)
    refused(cli("run", SOD, "--out", tmp_path / "x", *TINY), "(limit 1, lmcb.engine.limits.MAX_SNAPSHOTS)")
    assert not (tmp_path / "x").exists()
    code, _, errors = cli("run", SOD, "--out", tmp_path / "x", *TINY, "--allow-large")
    assert code == 0, errors
    assert len(list_snapshots(tmp_path / "x")) == 2


def test_every_shipped_scene_and_paper_case_is_within_the_bounds():
    from lmcb.engine.run import physics_from_scene
    from lmcb.engine.scene import load_scene, validate
    from lmcb.study.grid import Grid
    from lmcb.engine.yamlio import load_yaml

    scenes = [load_scene(p) for p in sorted(SCENES.glob("*.yaml"))]
    grid = Grid.load(ROOT / "experiments" / "grid.yaml")
    for profile in ("smoke", "quick", "paper"):
        scenes += [validate(load_yaml(grid.scene_yaml(case, profile))) for case in grid.cases("paper")]
    for scene in scenes:
        limits.check(scene, physics_from_scene(scene).effects())


# -- YAML ----------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, fragment", [
    ("name: a\nname: b\ndimension: 1\n", "found duplicate key 'name' (line 2"),
    ("name: sod\ndimension: 1\ntime:\n  t_end: 0.1\n  t_end: 0.2\n", "found duplicate key 't_end' (line 5"),
    ("name: sod\ndimension: 1\nphysics: {gamma: 1.4, gamma: 1.1}\n", "found duplicate key 'gamma'"),
    ("name: x\ntime: &a [*a]\n", "recursive structures are not allowed"),
    ("name: x\ndescription: !!python/object/apply:os.system ['echo owned']\n", "could not determine a constructor"),
    ("name: x\n\tdimension: 1\n", "cannot start any token"),
    ("[1, 2, 3]\n", "must hold a mapping"),
    ("", "must hold a mapping"),
])
def test_malformed_yaml_is_refused_in_one_line(cli, tmp_path, text, fragment):
    scene = tmp_path / "scene.yaml"
    scene.write_text(text)
    refused(cli("run", scene, "--out", tmp_path / "x"), fragment)
    assert not (tmp_path / "x").exists()


def test_an_alias_bomb_under_a_valid_key_is_refused_quickly(cli, tmp_path):
    lines = ["name: bomb", "dimension: 1", "l0: &l0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 10)}]" for i in range(1, 10)]
    lines += ["description: *l9"]  # 10^10 strings once expanded, under a key the schema knows
    scene = tmp_path / "bomb.yaml"
    scene.write_text("\n".join(lines) + "\n")
    t0 = time.perf_counter()
    refused(cli("run", scene, "--out", tmp_path / "x"), "aliases expand to more than", "MAX_NODES")
    assert time.perf_counter() - t0 < 5
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("content, fragment", [
    (b"\x7fELF\x02\x01\x01\x00" + bytes(range(256)) * 4, "is not UTF-8 text"),
    (b"name: x\x00\x00\n", "holds NUL bytes"),
    (b"# " + b"a" * (4 * 2**20) + b"\n", "more than a scene needs"),
])
def test_binary_and_huge_scene_files_are_refused(cli, tmp_path, content, fragment):
    scene = tmp_path / "scene.yaml"
    scene.write_bytes(content)
    refused(cli("run", scene, "--out", tmp_path / "x"), fragment)
    assert not (tmp_path / "x").exists()


def test_a_scene_that_is_a_directory_or_missing_is_refused(cli, tmp_path):
    refused(cli("run", tmp_path, "--out", tmp_path / "x"), "is a directory, not a scene file")
    refused(cli("run", tmp_path / "nope.yaml", "--out", tmp_path / "x"), "does not exist")
    assert not (tmp_path / "x").exists()


def test_an_override_that_is_not_yaml_is_refused(cli, tmp_path):
    refused(cli("run", SOD, "--out", tmp_path / "x", "--set", "physics.av={alpha: 1"), "--set", "not valid YAML")
    refused(cli("run", SOD, "--out", tmp_path / "x", "--set", "physics.av={alpha: 1, alpha: 2}"), "duplicate key")
    refused(cli("run", SOD, "--out", tmp_path / "x", "--set", "physics.av"), "expected key.path=value")
    assert not (tmp_path / "x").exists()


# -- non-finite numbers --------------------------------------------------------------------------

@pytest.mark.parametrize("override, key", [
    ("time.t_end=1e999", "time.t_end: inf is not a finite number"),
    ("time.t_start=-.inf", "time.t_start: -inf is not a finite number"),
    ("physics.gamma=.inf", "physics.gamma: inf is not a finite number"),
    ("physics.av.alpha=.nan", "physics.av.alpha: nan is not a finite number"),
    ("initial_conditions.h_factor=.inf", "initial_conditions.h_factor: inf is not a finite number"),
    ("boundaries.box_hi=[1e999]", "boundaries.box_hi[0]: inf is not a finite number"),
    ("output.dt_snapshot=.NaN", "output.dt_snapshot: nan is not a finite number"),
])
def test_non_finite_numbers_are_refused_by_key(cli, tmp_path, override, key):
    refused(cli("run", SOD, "--out", tmp_path / "x", "--set", override), key)
    assert not (tmp_path / "x").exists()


# -- checkpoints damaged inside their data ---------------------------------------------------

def _edit(path: Path, edit) -> None:
    with h5py.File(path, "r+") as f:
        edit(f)


def _same_snapshots(a: Path, b: Path) -> None:
    sa, sb = list_snapshots(a), list_snapshots(b)
    assert [p.name for p in sa] == [p.name for p in sb] and sa
    for pa, pb in zip(sa, sb):
        fa, fb = read_snapshot(pa), read_snapshot(pb)
        assert fa["header"]["Step"] == fb["header"]["Step"]
        for name, arr in fa["fields"].items():
            assert np.array_equal(arr, fb["fields"][name]), name
    assert (a / "rates.csv").read_text() == (b / "rates.csv").read_text()


def _prev_step(run: Path) -> int:
    with h5py.File(run / checkpoint.PREVIOUS, "r") as f:
        return int(f["clock"].attrs["step"])


@pytest.mark.parametrize("damage, reason", [
    (lambda f: f["particles/pos"].__setitem__((0, 0), f["particles/pos"][0, 0] + 1e-3), "checksum mismatch"),
    (lambda f: f["loop/next_snapshot"].write_direct(np.array(10**6)), "checksum mismatch"),
])
def test_a_checkpoint_damaged_inside_its_data_falls_back_to_the_previous_one(interrupted, tmp_path, caplog,
                                                                              damage, reason):
    run = copy_run(interrupted / "split", tmp_path / "run")
    good_prev = _prev_step(run)
    _edit(run / checkpoint.CURRENT, damage)
    with caplog.at_level(logging.WARNING, logger="lmcb.checkpoint"):
        second = run_scene(SCENES / "sedov.yaml", run, overrides=SEDOV_SMALL, resume=True, stop_after_steps=1)
    assert second["resumed_from"] == checkpoint.PREVIOUS
    assert any("checkpoint.h5 is unusable" in r.message and reason in r.message for r in caplog.records)
    # Rotation did not push the good previous checkpoint out for the damaged one.
    assert _prev_step(run) == good_prev
    third = run_scene(SCENES / "sedov.yaml", run, overrides=SEDOV_SMALL, resume=True)
    assert third["status"] == "completed"
    _same_snapshots(interrupted / "whole", run)  # the fallback reaches the same end, bit for bit


@pytest.mark.parametrize("field, value, reason", [
    ("particles/rho", np.nan, "density is not finite"),
    ("particles/h", -1.0, "smoothing length is not finite and positive"),
    ("loop/next_snapshot", 10**6, "next_snapshot = 1000000 is beyond"),
    ("loop/rates", np.inf, "five finite columns"),
])
def test_a_checkpoint_with_a_valid_checksum_but_impossible_state_falls_back(interrupted, tmp_path, caplog,
                                                                              field, value, reason):
    """A writer that computed its checksum over a broken state (or a forged file): the invariants catch it."""
    run = copy_run(interrupted / "split", tmp_path / "run")

    def forge(f):
        data = f[field][...]
        data.flat[0] = value
        del f[field]
        f[field] = data
        arrays = {k: f["particles"][k][...] for k in f["particles"]}
        clock = {k: f["clock"].attrs[k] for k in f["clock"].attrs}
        loop = {k: f["loop"][k][...] for k in f["loop"]}
        f.attrs["sha256"] = checkpoint._digest(int(f.attrs["n"]), int(f.attrs["next_id"]), f.attrs["scene_yaml"],
                                               arrays, clock, loop)

    _edit(run / checkpoint.CURRENT, forge)
    with caplog.at_level(logging.WARNING, logger="lmcb.checkpoint"):
        second = run_scene(SCENES / "sedov.yaml", run, overrides=SEDOV_SMALL, resume=True, stop_after_steps=1)
    assert second["resumed_from"] == checkpoint.PREVIOUS
    assert any(reason in r.message for r in caplog.records), [r.message for r in caplog.records]


def test_two_damaged_checkpoints_refuse_the_resume_in_one_line(cli, interrupted, tmp_path):
    run = copy_run(interrupted / "split", tmp_path / "run")
    _edit(run / checkpoint.CURRENT, lambda f: f["particles/vel"].__setitem__((3, 1), 7.0))
    _edit(run / checkpoint.PREVIOUS, lambda f: f["clock"].attrs.__setitem__("step", 0))
    before = {k: v for k, v in tree(run).items() if k != LOCK}
    refused(cli("run", SCENES / "sedov.yaml", "--out", run, "--resume", *[f"--set={k}={v}" for k, v in SEDOV_SMALL]),
            "no usable checkpoint", "checkpoint.h5: checksum mismatch", "checkpoint.prev.h5: checksum mismatch")
    assert {k: v for k, v in tree(run).items() if k != LOCK} == before


def test_a_checkpoint_of_the_format_before_checksums_still_resumes(interrupted, tmp_path):
    run = copy_run(interrupted / "split", tmp_path / "run")

    def downgrade(f):
        f.attrs["format_version"] = 1
        del f.attrs["sha256"]

    _edit(run / checkpoint.CURRENT, downgrade)
    record = run_scene(SCENES / "sedov.yaml", run, overrides=SEDOV_SMALL, resume=True)
    assert record["status"] == "completed" and record["resumed_from"] == checkpoint.CURRENT
    _same_snapshots(interrupted / "whole", run)


def test_a_state_that_does_not_validate_is_not_saved_and_rotates_nothing(interrupted, tmp_path):
    from lmcb.engine.particles import Particles

    run = copy_run(interrupted / "split", tmp_path / "run")
    before = tree(run)
    p = Particles(4)
    p.add(np.zeros((4, 3)), np.zeros((4, 3)), 1.0, 0.1, 1.0, 1.0)
    p.rho[2] = np.nan
    with pytest.raises(checkpoint.CheckpointError, match="density is not finite"):
        checkpoint.save(run, p, {"t": 0.0, "step": 0}, {}, "name: x\n")
    assert tree(run) == before


# -- the command line itself ---------------------------------------------------------------------

def test_usage_errors_are_one_line(cli):
    refused(cli("run"), "the following arguments are required")
    refused(cli("frobnicate"), "invalid choice")
    refused(cli("run", SOD, "--out", "x", "--bogus"), "unrecognized arguments")


def test_os_errors_of_other_commands_are_one_line(cli, tmp_path):
    refused(cli("reduce", tmp_path / "no-such-run"), "no record.json")
    refused(cli("combine", tmp_path / "missing.nc", "--out", tmp_path / "all.nc"), "missing.nc")


def test_an_internal_error_is_one_line_and_debug_shows_the_traceback(cli, monkeypatch):
    import lmcb.cli

    def broken(args):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(lmcb.cli, "_cmd_cases", broken)
    code, _, errors = cli("cases")
    assert code == EXIT_INTERNAL and errors == [
        "lmcb cases: internal error: ZeroDivisionError: a bug (rerun with --debug for the traceback)"]
    with pytest.raises(ZeroDivisionError):
        main(["cases", "--debug"])


def test_debug_shows_the_traceback_of_a_user_error(tmp_path):
    from lmcb.engine.scene import SceneError

    with pytest.raises(SceneError, match="time.t_end: inf"):
        main(["--debug", "run", str(SOD), "--out", str(tmp_path / "x"), "--set", "time.t_end=1e999"])
    assert not (tmp_path / "x").exists()
