"""The environment is pinned: requirements.lock (exported from uv.lock by ``make lock``) is what
``make venv`` installs, and what the conda environment of the workflow installs
(workflow/envs/lmcb.yaml and its post-deploy script); pyproject.toml keeps ranges."""
import hashlib
import re
import sys
from importlib import metadata
from pathlib import Path

import pytest

from conftest import ROOT

LOCK = ROOT / "requirements.lock"


def _pins():
    """(name, version, marker) of every requirement of the lock."""
    pins = []
    for line in LOCK.read_text().splitlines():
        m = re.match(r"^([A-Za-z0-9_.\-]+)==([^\s;\\]+)\s*(?:;\s*([^\\]+?))?\s*\\?$", line)
        if m:
            pins.append((m.group(1), m.group(2), m.group(3)))
    return pins


def test_the_lock_pins_every_requirement_with_hashes():
    text = LOCK.read_text()
    pins = _pins()
    names = {n.lower().replace("_", "-") for n, _, _ in pins}
    for dep in ("numpy", "numba", "xarray", "snakemake", "netcdf4", "snakemake-executor-plugin-slurm", "cfchecker"):
        assert dep in names, dep
    # every requirement carries its hashes (pip --require-hashes refuses the file otherwise)
    blocks = re.split(r"\n(?=[A-Za-z0-9])", text)
    assert all("--hash=sha256:" in b for b in blocks if re.match(r"^[A-Za-z0-9]", b)), "a pin without a hash"
    assert (ROOT / "uv.lock").is_file()
    # pyproject.toml keeps ranges: no exact pin there
    assert "==" not in (ROOT / "pyproject.toml").read_text()


def test_the_conda_environment_follows_the_lock():
    env = (ROOT / "workflow" / "envs" / "lmcb.yaml").read_text()
    digest = hashlib.sha256(LOCK.read_bytes()).hexdigest()
    assert f"# requirements.lock sha256: {digest}" in env, "run `make lock` (the conda env names the lock's hash)"
    post = (ROOT / "workflow" / "envs" / "lmcb.post-deploy.sh").read_text()
    assert "--require-hashes -r requirements.lock" in post and "--no-deps -e ." in post


@pytest.mark.skipif(Path(sys.prefix).resolve() != (ROOT / ".venv").resolve(),
                    reason="not the checkout's .venv (make venv): another environment need not follow the lock")
def test_make_venv_installed_the_locked_versions():
    from packaging.markers import Marker

    wrong = []
    for name, version, marker in _pins():
        if marker and not Marker(marker).evaluate():
            continue
        try:
            have = metadata.version(name)
        except metadata.PackageNotFoundError:
            wrong.append(f"{name}: missing (locked {version})")
            continue
        if have != version:
            wrong.append(f"{name}: {have} (locked {version})")
    assert not wrong, "the venv does not follow requirements.lock (rm .venv/.installed; make venv): " + ", ".join(wrong)
