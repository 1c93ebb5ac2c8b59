"""``pip install .`` outside a checkout gives a working ``lmcb`` whose only import name is ``lmcb``.

The wheel is built from a copy of the checkout's files (so that the build leaves nothing in the
checkout) and unpacked into a folder of its own: what pip installs. The command line then runs
from that folder with the checkout nowhere on the path, reading the experiments files installed
as package data (experiments/__init__.py). A fresh virtual environment with the dependencies and
a scene run is the ``slow`` test below (docs/design.md: the installed-package check).
"""
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import EXPERIMENTS, GRID_FILE, ROOT

CASE = "cubic-const-av-g1.1-inviscid"


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    src = tmp_path_factory.mktemp("src")
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split("\n")
    for name in filter(None, files):
        if (ROOT / name).is_file():
            (src / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, src / name)
    dist = tmp_path_factory.mktemp("dist")
    res = subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w", str(dist), str(src)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-3000:]
    (path,) = dist.glob("lmcb-*.whl")
    return path


def test_the_wheel_has_one_import_name_and_every_experiments_file(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    top = {n.split("/")[0] for n in names}
    assert {t for t in top if not t.endswith(".dist-info")} == {"lmcb"}
    (info,) = [t for t in top if t.endswith(".dist-info")]
    assert zipfile.ZipFile(wheel).read(f"{info}/top_level.txt").decode().split() == ["lmcb"]
    assert "lmcb = lmcb.cli:main" in zipfile.ZipFile(wheel).read(f"{info}/entry_points.txt").decode()
    shipped = {n[len("lmcb/experiments/"):] for n in names if n.startswith("lmcb/experiments/")}
    for path in EXPERIMENTS.rglob("*.yaml"):  # package-data must cover every experiments file
        assert path.relative_to(EXPERIMENTS).as_posix() in shipped
    for package in ("engine", "engine/physics", "analysis", "exact", "study", "cli"):
        assert f"lmcb/{package}/__init__.py" in names


def test_the_installed_cli_lists_and_resolves_cases_outside_the_checkout(wheel, tmp_path):
    site = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(site)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {**os.environ, "PYTHONPATH": str(site)}

    def lmcb(*args):
        code = "import sys; from lmcb.cli import main; sys.argv[0] = 'lmcb'; sys.exit(main())"
        return subprocess.run([sys.executable, "-c", code, *args], cwd=work, env=env, capture_output=True, text=True,
                              timeout=120)

    where = subprocess.run([sys.executable, "-c", "import lmcb.engine, lmcb.experiments as e; "
                            "print(lmcb.engine.__file__); print(e.path('grid.yaml'))"],
                           cwd=work, env=env, capture_output=True, text=True, check=True).stdout.split()
    assert all(Path(p).is_relative_to(site) for p in where), where
    from lmcb.study.grid import Grid

    grid = Grid.load(GRID_FILE)
    res = lmcb("cases")
    assert res.returncode == 0 and res.stdout.split() == grid.cases("paper"), res.stderr
    res = lmcb("case", CASE, "--profile", "smoke")
    assert res.returncode == 0 and res.stdout == grid.scene_yaml(CASE, "smoke"), res.stderr
    res = lmcb("cases", "--selection", "full")
    assert res.returncode == 0 and len(res.stdout.split()) == 1620


@pytest.mark.slow
def test_pip_install_into_a_fresh_venv_runs_a_scene(wheel, tmp_path):
    """The whole check of docs/design.md: a fresh venv, ``pip install`` with the dependencies, and
    ``lmcb cases``, ``lmcb case`` and a short ``lmcb run`` of the Sod scene outside the checkout
    (about 2 minutes: the dependencies, then numba compiles the installed copy)."""
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    res = subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet", str(wheel)],
                         capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    exe = str(venv / "bin" / "lmcb")
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba"), "NUMBA_NUM_THREADS": "1"}
    run = lambda *a: subprocess.run([exe, *a], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert run("cases").stdout.split()[0] == CASE
    assert run("case", CASE).returncode == 0
    shutil.copy(EXPERIMENTS / "scenes" / "sod.yaml", tmp_path / "sod.yaml")
    res = run("run", "sod.yaml", "--out", "sod", "--set", "time.t_end=0.01")
    assert res.returncode == 0 and (tmp_path / "sod" / "snapshots" / "snap_00001.h5").is_file(), res.stderr[-3000:]
