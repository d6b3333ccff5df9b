"""Each package's ``__init__`` docstring says which of the project's packages it may import, and its
modules import no other: read from the source (every ``import`` and ``from ... import``, also inside
functions), checked against the docstring.

The docstring's rule, in words: a sentence with "may import" names the packages allowed (``bore_*``
names); "imports no other package" allows none; a sentence that names one of the package's modules
(``pkg.module``) and another package and says "import" allows that one module that one package (a
documented exception, such as a one-release alias).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

SRC = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"
PROJECT_PREFIX = "bore_"


def _packages() -> dict[str, Path]:
    """The project's Python packages: name -> its source folder."""
    return {
        p.parent.name: p.parent
        for p in sorted(SRC.glob(f"{PROJECT_PREFIX}*/{PROJECT_PREFIX}*/__init__.py"))
        if p.parent.name == p.parent.parent.name
    }


def _sentences(doc: str) -> list[str]:
    return [s for s in re.split(r"(?<=[.;])\s+", " ".join(doc.split())) if s]


def _named(sentence: str) -> set[str]:
    return set(re.findall(rf"\b({PROJECT_PREFIX}\w+(?:\.\w+)*)", sentence))


def import_rule(package: str, doc: str) -> tuple[set[str], dict[str, set[str]]] | None:
    """(packages every module may import, extra packages per module) from a package docstring, or
    None when it states no rule."""
    allowed: set[str] = set()
    stated = False
    exceptions: dict[str, set[str]] = {}
    for sentence in _sentences(doc):
        lower = sentence.lower()
        if "may import" in lower:
            stated = True
            allowed |= {n.split(".")[0] for n in _named(sentence)} - {package}
        elif "imports no other package" in lower:
            stated = True
        elif "import" in lower:
            names = _named(sentence)
            own = {n for n in names if n.startswith(package + ".")}
            others = {n.split(".")[0] for n in names} - {package}
            for module in own:
                exceptions.setdefault(module, set()).update(others)
    return (allowed, exceptions) if stated else None


def _imports(path: Path) -> set[str]:
    """Top-level names of every absolute import in a source file."""
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def _module_name(package: str, folder: Path, path: Path) -> str:
    parts = path.relative_to(folder).with_suffix("").parts
    return ".".join((package, *parts[:-1])) if parts[-1] == "__init__" else ".".join((package, *parts))


def test_the_rule_is_read_from_a_docstring() -> None:
    doc = (
        "Things. May import bore_a and bore_b (their public modules). ``bore_x.alias`` is the alias "
        "of ``bore_c.main``, the only import of the package above."
    )
    assert import_rule("bore_x", doc) == ({"bore_a", "bore_b"}, {"bore_x.alias": {"bore_c"}})
    assert import_rule("bore_y", "The bottom: it imports no other package of the project.") == (set(), {})
    assert import_rule("bore_z", "A package that says nothing about its imports.") is None


@pytest.mark.parametrize("package", sorted(_packages()))
def test_package_imports_only_what_its_docstring_allows(package: str) -> None:
    folder = _packages()[package]
    doc = ast.get_docstring(ast.parse((folder / "__init__.py").read_text())) or ""
    rule = import_rule(package, doc)
    assert rule is not None, f"{package}/__init__.py: the docstring does not say what the package may import"
    allowed, exceptions = rule
    project = set(_packages())
    wrong = {}
    for path in sorted(folder.rglob("*.py")):
        module = _module_name(package, folder, path)
        imported = (_imports(path) & project) - {package}
        extra = imported - allowed - exceptions.get(module, set())
        if extra:
            wrong[module] = sorted(extra)
    assert not wrong, (
        f"{package} may import {sorted(allowed) or 'no other package'}; imports beyond it: {wrong}"
    )
