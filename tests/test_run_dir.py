"""What a run directory guarantees, tested on real processes (issue 26, docs/design.md "The run
directory"): kill -9 at random moments and --resume reach the uninterrupted run bit for bit; of
concurrent writers into one directory exactly one runs and the others are refused naming it; a
full disk ends the run cleanly (exit 4, record.json failed with the errno and the file, no
traceback, no segfault, no temporaries) and --resume continues once there is room.
"""
from __future__ import annotations

import json
import os
import random
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lmcb.cli import EXIT_CONFIG, EXIT_IO
from lmcb.engine.rundir import LOCK, survey
from lmcb.engine.run import run_scene
from lmcb.engine.snapshots import list_snapshots, read_snapshot

from conftest import ROOT, SCENES

SEDOV = SCENES / "sedov.yaml"
SOD = SCENES / "sod.yaml"
# ~60 steps in ~3 s of stepping after ~2 s of start-up; a checkpoint every 0.2 s of wall time and a
# snapshot every few steps, so that kills land in steps, in writes and between checkpoints.
KILL_SCENE = [("initial_conditions.n_side", 16), ("time.t_end", 0.08), ("output.dt_snapshot", 0.005),
              ("output.dt_rates", 0.0025), ("output.checkpoint_every_s", 0.2)]
# 800 particles and 21 snapshots (~2.5 MB in all): small enough for a tmpfs of a few hundred kB to fill.
DISK_SCENE = [("initial_conditions.n_per_length", 400), ("time.t_end", 0.2), ("output.dt_snapshot", 0.01)]


def lmcb_args(scene, out, overrides, *flags):
    return [sys.executable, "-m", "lmcb.cli", "run", str(scene), "--out", str(out),
            *[f"--set={k}={v}" for k, v in overrides], *flags]


def assert_same_run(a: Path, b: Path) -> None:
    sa, sb = list_snapshots(a), list_snapshots(b)
    assert [p.name for p in sa] == [p.name for p in sb] and sa
    for pa, pb in zip(sa, sb):
        fa, fb = read_snapshot(pa), read_snapshot(pb)
        assert (fa["header"]["Time"], fa["header"]["Step"]) == (fb["header"]["Time"], fb["header"]["Step"])
        for name, arr in fa["fields"].items():
            assert np.array_equal(arr, fb["fields"][name]), f"{pa.name}:{name} differs"
    assert (a / "rates.csv").read_text() == (b / "rates.csv").read_text()


def no_temporaries(out: Path) -> None:
    assert survey(out).temporaries == [], survey(out).temporaries
    assert not [p for p in out.rglob("*") if ".tmp-" in p.name]


@pytest.fixture(scope="module")
def kill_reference(tmp_path_factory) -> tuple[Path, float]:
    """The uninterrupted run, and the wall time of the same command (start-up included): the kills
    come at moments drawn within it, however fast the machine and however warm the cache."""
    out = tmp_path_factory.mktemp("whole") / "run"
    assert run_scene(SEDOV, out, overrides=KILL_SCENE)["status"] == "completed"  # compiles, when the cache is cold
    timed = tmp_path_factory.mktemp("timed") / "run"
    start = time.perf_counter()
    subprocess.run(lmcb_args(SEDOV, timed, KILL_SCENE), cwd=ROOT, check=True, capture_output=True, timeout=600)
    return out, time.perf_counter() - start


def _kill_loop(reference: tuple[Path, float], out: Path, kills: int, seed: int) -> int:
    """Start ``lmcb run --resume`` and kill -9 it at a random moment, ``kills`` times (or until a leg
    completes), then let it finish; returns how many legs were killed."""
    reference, wall = reference
    rng = random.Random(seed)
    killed = 0
    for _ in range(kills):
        proc = subprocess.Popen(lmcb_args(SEDOV, out, KILL_SCENE, "--resume"), cwd=ROOT,
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            proc.wait(timeout=rng.uniform(0.1, 0.9) * wall)
        except subprocess.TimeoutExpired:
            proc.kill()  # SIGKILL: no handler, no checkpoint, no record, the lock dropped by the kernel
            killed += 1
        _, err = proc.communicate(timeout=60)
        assert proc.returncode in (0, -9), err
        assert "Traceback" not in err, err
        if proc.returncode == 0:
            break
    res = subprocess.run(lmcb_args(SEDOV, out, KILL_SCENE, "--resume"), cwd=ROOT, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-2000:]
    record = json.loads((out / "record.json").read_text())
    assert record["status"] == "completed"
    no_temporaries(out)
    assert_same_run(reference, out)
    return killed


def test_kill_9_at_random_moments_then_resume_is_bit_identical(kill_reference, tmp_path):
    killed = _kill_loop(kill_reference, tmp_path / "run", kills=4, seed=26)
    assert killed >= 2  # the loop did interrupt the run (each kill comes within 10-90 % of a whole run's time)


@pytest.mark.slow
def test_kill_9_many_times(kill_reference, tmp_path):
    assert _kill_loop(kill_reference, tmp_path / "run", kills=25, seed=2026) >= 10


def test_of_concurrent_writers_one_runs_and_the_others_are_refused_naming_it(tmp_path):
    out = tmp_path / "run"
    variants = [((), 0.5), (("--force",), 0.6), (("--resume-if-same",), 0.7)]  # different scenes: a mix would show
    procs = [subprocess.Popen(lmcb_args(SEDOV, out, KILL_SCENE + [("physics.av.alpha", alpha)], *flags), cwd=ROOT,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for flags, alpha in variants]
    results = [(p, *p.communicate(timeout=600)) for p in procs]
    winners = [(p, alpha) for (p, _, _), (_, alpha) in zip(results, variants) if p.returncode == 0]
    assert len(winners) == 1, [(p.returncode, err[-500:]) for p, _, err in results]
    (winner, alpha), = winners
    for proc, _, err in results:
        if proc is winner:
            continue
        assert proc.returncode == EXIT_CONFIG, err
        lines = [line for line in err.splitlines() if line.startswith("lmcb run:")]
        assert lines == [f"lmcb run: {out} is in use by another run (pid {winner.pid} on host {socket.gethostname()}, "
                         f"case sedov, since {json.loads((out / LOCK).read_text())['started']}); wait for it to end or "
                         "choose another --out"], err
    # One run's files only: the record, scene.yaml and every snapshot of the winner's scene.
    record = json.loads((out / "record.json").read_text())
    assert record["status"] == "completed" and record["config"]["physics"]["av"]["alpha"] == alpha
    scene_yaml = (out / "scene.yaml").read_text()
    assert all(read_snapshot(p)["config_yaml"] == scene_yaml for p in list_snapshots(out))
    assert json.loads((out / LOCK).read_text())["pid"] == winner.pid


@pytest.fixture
def tmpfs(tmp_path):
    """A small tmpfs (root only): ``mount(size)`` mounts it, ``resize(size)`` grows it."""
    if os.geteuid() != 0:
        pytest.skip("the full-disk test mounts a small tmpfs, which needs root")
    mnt = tmp_path / "disk"
    mnt.mkdir()
    state = {"mounted": False}

    class Disk:
        path = mnt

        @staticmethod
        def mount(size):
            if subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(mnt)]).returncode:
                pytest.skip("cannot mount a tmpfs here (a container without CAP_SYS_ADMIN?)")
            state["mounted"] = True

        @staticmethod
        def resize(size):
            subprocess.run(["mount", "-o", f"remount,size={size}", str(mnt)], check=True)

    yield Disk
    if state["mounted"]:
        subprocess.run(["umount", str(mnt)], check=True)


@pytest.fixture(scope="module")
def disk_reference(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("disk-whole") / "run"
    assert run_scene(SOD, out, overrides=DISK_SCENE)["status"] == "completed"
    return out


@pytest.mark.parametrize("fraction", [0.02, 0.15, 0.3, 0.6])
def test_a_full_disk_ends_the_run_cleanly_and_resume_continues(tmpfs, disk_reference, fraction):
    needed = sum(p.stat().st_size for p in disk_reference.rglob("*") if p.is_file())
    tmpfs.mount(f"{int(fraction * needed) // 4096 * 4096 + 8192}")
    out = tmpfs.path / "run"
    # The resource check sees that the run will not fit, and says so before it starts ...
    res = subprocess.run(lmcb_args(SOD, out, DISK_SCENE), cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert res.returncode == EXIT_CONFIG and "free where" in res.stderr and not out.exists(), res.stderr
    # ... and --allow-large runs it into the full disk.
    res = subprocess.run(lmcb_args(SOD, out, DISK_SCENE, "--allow-large"), cwd=ROOT, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == EXIT_IO, (res.returncode, res.stderr[-3000:])  # not -11 (the segfault of issue 26)
    assert "Traceback" not in res.stderr and "Exception ignored" not in res.stderr, res.stderr[-3000:]
    no_temporaries(out)
    if (out / "record.json").exists():
        record = json.loads((out / "record.json").read_text())
        assert record["status"] == "failed" and record["io_error"]["errno"] == 28
        assert record["io_error"]["code"] == "ENOSPC" and record["io_error"]["file"].startswith(str(out))
        assert "No space left on device" in record["error"] and record["io_error"]["file"] in record["error"]
    else:  # not even the record fit: the one line on stderr says so, and no older record stays behind
        lines = [line for line in res.stderr.splitlines() if line.startswith("lmcb run:")]
        assert len(lines) == 1 and "could not write" in lines[0] and "record.json" in lines[0], res.stderr
        assert "No space left on device" in lines[0] and "the run failed" in lines[0]
    # Room again: the run resumes from its last good checkpoint (or starts afresh) and ends as if nothing happened.
    tmpfs.resize(f"{4 * needed // 4096 * 4096}")
    res = subprocess.run(lmcb_args(SOD, out, DISK_SCENE, "--resume"), cwd=ROOT, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    assert json.loads((out / "record.json").read_text())["status"] == "completed"
    no_temporaries(out)
    assert_same_run(disk_reference, out)


def test_a_real_process_refuses_bad_input_in_one_line_without_a_traceback(tmp_path):
    (tmp_path / "file").write_text("x")
    for args, fragment in [(["--set", "time.t_end=1e999"], "time.t_end: inf is not a finite number"),
                           (["--set", "output.dt_snapshot=1e-300"], "output.dt_snapshot: 1e-300 implies"),
                           (["--out", str(tmp_path / "file")], "is a file, not a directory")]:
        out = ["--out", str(tmp_path / "x")] if "--out" not in args else []
        res = subprocess.run([sys.executable, "-m", "lmcb.cli", "run", str(SOD), *out, *args], cwd=ROOT,
                             capture_output=True, text=True, timeout=300)
        assert res.returncode == EXIT_CONFIG and res.stderr.count("\n") == 1 and fragment in res.stderr, res.stderr
        assert not (tmp_path / "x").exists()
