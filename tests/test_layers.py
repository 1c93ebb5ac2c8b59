"""The layers of the one package ``lmcb`` import one way (docs/design.md):

    lmcb.cli  ->  lmcb.study  ->  lmcb.analysis  ->  lmcb.engine

each layer only what lies to its right; the leaves (``lmcb.exact``, the analytic solutions, and
``lmcb.caseid``, the case-id codec) import no other part of lmcb, and every layer may use them.
``lmcb.experiments`` (the installed experiments files) is for the command line's defaults alone:
every other layer is given the files it reads.
The source of every module is read (``ast``), so an import inside a function counts as much as
one at the top, and so do the modules ``import_module`` and ``load_variant`` are given by name.
"""
import ast
from pathlib import Path

import pytest

import lmcb

#: Where each part of the package lives in the checkout (pyproject.toml's package-dir).
ROOT = Path(lmcb.__file__).resolve().parent.parent
FOLDERS = {"lmcb.engine": ROOT / "engine", "lmcb.analysis": ROOT / "analysis", "lmcb.study": ROOT / "lmcb" / "study",
           "lmcb.cli": ROOT / "lmcb" / "cli", "lmcb.exact": ROOT / "lmcb" / "exact",
           "lmcb.experiments": ROOT / "experiments"}
LEAVES = ("lmcb.exact", "lmcb.caseid")
DATA = "lmcb.experiments"
#: The layers from the bottom up: a module may import its own layer, the layers below and the leaves.
LAYERS = ("lmcb.engine", "lmcb.analysis", "lmcb.study", "lmcb.cli")


def modules():
    """(module name, path) of every module of lmcb."""
    out = [("lmcb", ROOT / "lmcb" / "__init__.py"), ("lmcb.caseid", ROOT / "lmcb" / "caseid.py")]
    for package, folder in FOLDERS.items():
        for path in sorted(folder.rglob("*.py")):
            rel = path.relative_to(folder).with_suffix("")
            parts = [p for p in rel.parts if p != "__init__"]
            out.append((".".join([package, *parts]), path))
    return out


def imported(path: Path, module: str) -> set[str]:
    """Every lmcb module the source of ``path`` imports, by statement or by name."""
    tree = ast.parse(path.read_text(), str(path))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package.split(".")[: len(package.split(".")) - node.level + 1] + ([base] if base else []))
            names.add(base)
            names.update(f"{base}.{a.name}" for a in node.names)  # `from lmcb import study` imports lmcb.study
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", None)) in (
                "import_module", "load_variant"):
            if node.args and isinstance(node.args[0], ast.Constant) and isinstance(node.args[0].value, str):
                names.add(node.args[0].value)
    return {n for n in names if n == "lmcb" or n.startswith("lmcb.")}


def part_of(name: str) -> str | None:
    for part in (*LAYERS, *LEAVES, DATA):
        if name == part or name.startswith(part + "."):
            return part
    return None


def violations() -> list[str]:
    bad = []
    for module, path in modules():
        own = part_of(module)
        for name in sorted(imported(path, module)):
            target = part_of(name)
            if target is None:  # `import lmcb` itself, or `from lmcb import X` read as the package
                continue
            if target == DATA:
                ok = own == "lmcb.cli"
            elif own in (*LEAVES, DATA):
                ok = target == own
            elif own in LAYERS:
                ok = target in LEAVES or LAYERS.index(target) <= LAYERS.index(own)
            else:  # lmcb/__init__.py: a docstring only
                ok = False
            if not ok:
                where = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
                bad.append(f"{module} ({where}) imports {name}")
    return bad


def test_every_layer_imports_only_the_layers_below_it_and_the_leaves():
    assert violations() == []


def test_the_engine_imports_no_analysis_study_or_cli():
    """The rule the issue states, spelled out for the engine alone."""
    for module, path in modules():
        if module.startswith("lmcb.engine"):
            above = {n for n in imported(path, module) if part_of(n) in ("lmcb.analysis", "lmcb.study", "lmcb.cli")}
            assert not above, (module, above)


def test_the_walk_sees_every_module_and_catches_a_wrong_import(tmp_path, monkeypatch):
    """The check can fail: a module of the engine that imports the analysis is reported."""
    names = {m for m, _ in modules()}
    assert {"lmcb.engine.run", "lmcb.engine.physics.dissipation", "lmcb.analysis.claims", "lmcb.study.grid",
            "lmcb.cli", "lmcb.exact.riemann", "lmcb.analysis.db", "lmcb.analysis.db.results"} <= names
    bad = tmp_path / "engine"
    bad.mkdir()
    (bad / "leak.py").write_text("def f():\n    from lmcb.analysis import claims\n    return claims\n")
    (bad / "leak2.py").write_text("import importlib\nimportlib.import_module('lmcb.study.grid')\n")
    monkeypatch.setitem(FOLDERS, "lmcb.engine", bad)
    assert sorted({v.split(" (")[0] for v in violations() if "leak" in v}) == ["lmcb.engine.leak", "lmcb.engine.leak2"]


@pytest.mark.parametrize("name", ["engine", "analysis"])
def test_the_folders_do_not_import_under_their_bare_names(name, monkeypatch):
    """From the checkout's root, ``import engine`` would find the folder: it refuses (numba would
    otherwise cache every module of it a second time, under the second name)."""
    import importlib
    import sys

    monkeypatch.syspath_prepend(str(ROOT))
    sys.modules.pop(name, None)
    with pytest.raises(ImportError, match=f"lmcb.{name}"):
        importlib.import_module(name)


def test_pyproject_lists_every_package():
    """pyproject.toml lists the packages rather than finding them: a subpackage left out of the list
    imports in the editable checkout but is missing from a built wheel."""
    import tomllib

    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {"lmcb"} | {".".join([package, *init.parent.relative_to(folder).parts])
                        for package, folder in FOLDERS.items() for init in folder.rglob("__init__.py")}
    assert found - listed == set(), "add these to [tool.setuptools] packages in pyproject.toml"
