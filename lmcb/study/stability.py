"""The stability suite of hard cases (issue 7; user demand 2): read it, run each case, judge it, tabulate it.

The cases are declared in ``experiments/stability.yaml``: a scene (a base file plus dotted
overrides, or an inline scene), the energy bound it must keep and the name of its own check
(a function of ``lmcb.analysis.stability``, which also gives the verdict and writes the table).

    lmcb stability run [--long] [--only NAME ...] [--out results/stability] [--failure-ok]
    snakemake stability
    lmcb stability list

write ``stability.csv`` and ``stability.md`` and one run directory per case.
``tests/test_stability.py`` (marker ``hard``) runs the same cases in CI; the ``long`` variants are
marked ``slow``.
"""
from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from lmcb.analysis.stability import CHECKS, judge, write_table
from lmcb.engine.yamlio import load_yaml

CASE_KEYS = {"what", "base", "scene", "set", "energy_bound", "check", "long", "expect_error"}


class SuiteError(ValueError):
    """A stability-suite file that cannot be used (the message names the case and key)."""


@dataclass
class HardCase:
    name: str
    what: str
    energy_bound: float
    check: str
    base: str | None = None
    inline: dict | None = None
    overrides: dict = field(default_factory=dict)
    long: bool = False
    expect_error: str | None = None  # a limit the case crosses on purpose: it must stop with this message
    root: Path | None = None  # the directory ``base`` is relative to: the suite file's

    def scene(self) -> dict:
        """The resolved scene (validated like any scene file)."""
        from lmcb.engine import scene as scene_mod  # the engine (numba) only where a scene is resolved

        if self.base is not None:
            path = Path(self.root or ".") / self.base
            if not path.is_file():
                raise SuiteError(f"stability case {self.name}: base scene {self.base!r} does not exist")
            raw = scene_mod.load_yaml(path.read_text())
        else:
            raw = copy.deepcopy(self.inline)
        for key, value in self.overrides.items():
            scene_mod.set_key(raw, key, copy.deepcopy(value))
        try:
            return scene_mod.validate(raw)
        except scene_mod.SceneError as exc:
            raise SuiteError(f"stability case {self.name}: {exc}") from None


def load_suite(path) -> dict[str, HardCase]:
    """Every case of the suite file, checked: known keys, one scene source, a known check.
    A case's ``base`` scene file is relative to the suite file."""
    path = Path(path)
    data = load_yaml(path.read_text())
    if not isinstance(data, dict) or not isinstance(data.get("cases"), dict):
        raise SuiteError(f"{path}: expected a mapping with a `cases` mapping")
    cases = {}
    for name, spec in data["cases"].items():
        if not isinstance(spec, dict):
            raise SuiteError(f"stability case {name}: expected a mapping")
        extra = set(spec) - CASE_KEYS
        if extra:
            raise SuiteError(f"stability case {name}: unknown key(s) {sorted(extra)}; allowed: {sorted(CASE_KEYS)}")
        if ("base" in spec) == ("scene" in spec):
            raise SuiteError(f"stability case {name}: give exactly one of `base` (a scene file) or `scene` (inline)")
        required = ("what",) if "expect_error" in spec else ("what", "energy_bound", "check")
        for key in required:
            if key not in spec:
                raise SuiteError(f"stability case {name}: `{key}` is required")
        if spec.get("check", "none") not in CHECKS:
            raise SuiteError(f"stability case {name}: check {spec['check']!r} is unknown; allowed: {sorted(CHECKS)}")
        cases[name] = HardCase(name=name, what=spec["what"], energy_bound=float(spec.get("energy_bound", math.inf)),
                               check=spec.get("check", "none"), base=spec.get("base"), inline=spec.get("scene"),
                               overrides=dict(spec.get("set", {})), long=bool(spec.get("long", False)),
                               expect_error=spec.get("expect_error"), root=path.parent)
    return cases


def run_case(case: HardCase, out: Path) -> dict:
    """Run one hard case into ``out`` (fresh) and judge it."""
    from lmcb.engine.run import Run

    scene = case.scene()
    record = Run(scene, out, force=True).execute()  # the suite owns its run directories
    return judge(case, scene, record, out)


def run_suite(out, suite, names=None, long: bool = False) -> pd.DataFrame:
    """Run the chosen cases of the suite file ``suite`` (default: every case that is not a long
    variant) and write the table."""
    import logging

    log = logging.getLogger("lmcb.stability")
    cases = load_suite(suite)
    unknown = sorted(set(names or ()) - set(cases))
    if unknown:
        raise SuiteError(f"unknown stability case(s) {unknown}; allowed: {sorted(cases)}")
    chosen = [c for c in cases.values() if (c.name in names if names else long or not c.long)]
    out = Path(out)
    rows = []
    for k, case in enumerate(chosen, 1):
        log.info("stability %d/%d: %s", k, len(chosen), case.name)
        t0 = time.perf_counter()
        row = run_case(case, out / case.name)
        log.info("  %s in %.1f s: %s", row["verdict"], time.perf_counter() - t0, row["check_detail"])
        rows.append(row)
    return write_table(rows, out)
