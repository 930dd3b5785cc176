"""Conventions the code keeps: no private names across modules, engine tests import no problems, no files cited
from outside the repository."""

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("workbench", "linearize", "problems")


def python_files(*folders):
    for folder in folders:
        yield from sorted((ROOT / folder).rglob("*.py"))


def private_imports(path: Path) -> list[str]:
    """``from m import _x`` and ``m._x`` for modules ``m`` this file imports (dunder names are fine)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    found, modules = [], set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            for a in node.names:
                if a.name.startswith("_") and not a.name.startswith("__"):
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno}: from {node.module} import {a.name}")
        elif isinstance(node, ast.Import):
            modules.update((a.asname or a.name).split(".")[0] for a in node.names)
    for node in ast.walk(tree):
        if (
            isinstance(node, ast.Attribute)
            and isinstance(node.value, ast.Name)
            and node.value.id in modules
            and node.attr.startswith("_")
            and not node.attr.startswith("__")
        ):
            found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.value.id}.{node.attr}")
    return found


def test_no_module_imports_a_private_name_of_another():
    bad = [hit for f in python_files(*PACKAGES, "tests") for hit in private_imports(f)]
    assert not bad, "private names used across modules:\n" + "\n".join(bad)


def test_engine_and_linearisation_do_not_import_problems():
    for folder, banned in (
        ("workbench", ("linearize", "problems")),
        ("linearize", ("problems",)),
        ("tests/workbench", ("problems",)),
        ("tests/linearize", ("problems",)),
    ):
        for f in python_files(folder):
            tree = ast.parse(f.read_text())
            for node in ast.walk(tree):
                names = (
                    [a.name for a in node.names]
                    if isinstance(node, ast.Import)
                    else [node.module or ""]
                    if isinstance(node, ast.ImportFrom)
                    else []
                )
                for n in names:
                    assert n.split(".")[0] not in banned, f"{f.relative_to(ROOT)}:{node.lineno} imports {n}"


def test_no_file_outside_the_repository_is_cited():
    texts = list(python_files(*PACKAGES, "tests")) + sorted((ROOT / "docs").rglob("*.md")) + [ROOT / "README.md"]
    texts += sorted((ROOT / "reports").rglob("*.md"))
    for f in texts:
        if f.resolve() == Path(__file__).resolve():
            continue  # this file names the needles
        t = f.read_text()
        for needle in ("DESIGN.md", "TARGET-LAYOUT", "../shared", "STYLE.md"):
            assert needle not in t, f"{f.relative_to(ROOT)} cites {needle}, which is not in the repository"
