"""The shared names (experiments, stages, final fitness, presets, run statuses) are spelled once: in
worker/names.py and storage/records.py (and in worker/portable_controller.py, which runs without swarmevo).
Anywhere else in the code a name written as a string literal fails this test; use the enum member (it is the
same string)."""

import ast
from pathlib import Path

from storage.records import RunStatus
from worker.names import Experiment, FinalFitness, PresetName, Stage

ROOT = Path(__file__).resolve().parents[1]
NAMES = {str(m) for enum in (Experiment, Stage, FinalFitness, PresetName, RunStatus) for m in enum}
DEFINED_IN = {
    "worker/names.py",
    "storage/records.py",
    "worker/portable_controller.py",
}  # copied alone, without swarmevo: it spells the names it reads


def _docstrings(tree: ast.AST) -> set[int]:
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
            for statement in node.body:
                if isinstance(statement, ast.Expr) and isinstance(statement.value, ast.Constant):
                    out.add(id(statement.value))  # a docstring, or an attribute's docstring
    return out


def literals(path: Path) -> list[str]:
    tree = ast.parse(path.read_text())
    docs = _docstrings(tree)
    return [
        f"{path.relative_to(ROOT)}:{node.lineno}: {node.value!r}"
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant)
        and isinstance(node.value, str)
        and node.value in NAMES
        and id(node) not in docs
    ]


def test_no_shared_name_is_spelled_as_a_literal_outside_its_enum():
    found = []
    for package in ("api", "services", "worker", "storage"):
        for path in sorted((ROOT / package).rglob("*.py")):
            rel = path.relative_to(ROOT).as_posix()
            if rel in DEFINED_IN or "/migrations/" in rel:
                continue
            found += literals(path)
    assert not found, "use the enum member instead of:\n" + "\n".join(found)


def test_the_check_finds_a_literal():
    probe = ROOT / "tests" / "_names_probe.py"
    probe.write_text('"""A docstring that says composite is fine."""\nARM = "composite"\n')
    try:
        assert literals(probe) == ["tests/_names_probe.py:2: 'composite'"]
    finally:
        probe.unlink()
