"""The package layout: stages import only lower stages, modules and classes stay small, every
stage says what it reads and writes, and every test file mirrors a module."""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "sr_mjx"
TESTS = Path(__file__).resolve().parent
# Lower stages never import higher ones; stages of one rank do not import each other.
RANK = {"common": 0, "assets": 1, "world": 2, "reach": 3, "grasps": 3, "plan": 4, "scenes": 5, "perception": 5,
        "bench": 6, "cli": 7}
MAX_MODULE_LINES = 400
MAX_CLASS_LINES = 160


def _modules():
    return sorted(p for p in PACKAGE.rglob("*.py"))


def _stage(path: Path) -> str | None:
    rel = path.relative_to(PACKAGE).parts
    return rel[0] if len(rel) > 1 else None


def _imported_stages(path: Path):
    """(line, stage) of every sr_mjx import in a module, lazy ones inside functions included."""
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    package = parts[:-1] if path.name != "__init__.py" else parts[:-1]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = list(package[: len(package) - node.level + 1])
                target = base + (node.module.split(".") if node.module else [])
            else:
                target = (node.module or "").split(".")
            names = [a.name for a in node.names]
        elif isinstance(node, ast.Import):
            target, names = None, [a.name for a in node.names]
            for n in names:
                if n.startswith("sr_mjx."):
                    yield node.lineno, n.split(".")[1]
            continue
        else:
            continue
        if not target or target[0] != "sr_mjx":
            continue
        if len(target) > 1:
            yield node.lineno, target[1]
        else:  # from sr_mjx import x
            for n in names:
                if n in RANK:
                    yield node.lineno, n


def test_every_module_belongs_to_a_known_stage():
    """Every module lives in one of the stage subpackages (only ``__init__`` at the top)."""
    stray = [p.name for p in PACKAGE.glob("*.py") if p.name != "__init__.py"]
    assert not stray, f"modules outside a stage subpackage: {stray}"
    unknown = {_stage(p) for p in _modules()} - set(RANK) - {None}
    assert not unknown, f"subpackages without a rank in the layout: {unknown}"


def test_stages_import_only_lower_stages():
    """No import (top-level or lazy) goes from a stage to a higher one or sideways to one of equal rank."""
    bad = []
    for path in _modules():
        here = _stage(path)
        if here is None:
            continue
        for line, there in _imported_stages(path):
            if there != here and there in RANK and RANK[there] >= RANK[here]:
                bad.append(f"{path.relative_to(PACKAGE)}:{line} imports {there}")
    assert not bad, "upward or sideways imports:\n" + "\n".join(bad)


def test_modules_and_classes_stay_small():
    """No module over 400 lines, no class over 160 lines."""
    big = []
    for path in _modules():
        text = path.read_text()
        if len(text.splitlines()) > MAX_MODULE_LINES:
            big.append(f"{path.relative_to(PACKAGE)}: {len(text.splitlines())} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.ClassDef) and node.end_lineno - node.lineno + 1 > MAX_CLASS_LINES:
                big.append(f"{path.relative_to(PACKAGE)}: class {node.name} {node.end_lineno - node.lineno + 1} lines")
    assert not big, "\n".join(big)


@pytest.mark.parametrize("stage", sorted(RANK))
def test_each_stage_says_what_it_reads_and_writes(stage):
    """Each stage's ``__init__.py`` has a docstring (what the stage is, reads and writes)."""
    doc = ast.get_docstring(ast.parse((PACKAGE / stage / "__init__.py").read_text()))
    assert doc and len(doc) > 80, f"sr_mjx/{stage}/__init__.py needs a docstring saying what the stage reads and writes"


def test_test_files_mirror_modules():
    """``tests/<stage>/test_<module>.py`` exists only for a module ``sr_mjx/<stage>/<module>.py``."""
    orphans = []
    for test in TESTS.glob("*/test_*.py"):
        module = PACKAGE / test.parent.name / (test.stem[len("test_"):] + ".py")
        if test.parent.name == "cli" and test.stem == "test_cli":
            continue  # the CLI as a whole, through main()
        if not module.is_file():
            orphans.append(str(test.relative_to(TESTS)))
    assert not orphans, f"test files without a module of that name: {orphans}"
