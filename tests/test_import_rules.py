"""The dependency order of the packages, as each package's ``__init__`` docstring states it.

Each docstring has a sentence "May import <packages>" (the project's packages it may import besides its
own; none named: none) and, where some modules sit above the rule, lines "may also import <package>:
``<module>``, ...". Every ``import`` of a package's sources (also those inside functions) is read
from the source tree, and a module may reach, through the modules of its own package that it imports,
only the packages its rule allows: a module that may not import bore_control cannot get it through one
that may. Static (no import is executed), so it also covers code that runs only in some paths.
"""

from __future__ import annotations

import ast
import re
import xml.etree.ElementTree as ET
from functools import cache
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

SRC = Path(__file__).resolve().parents[1] / "ros2_ws" / "src"
#: the project's Python packages, bottom of the dependency order first
PACKAGES = ("bore_description", "bore_common", "bore_control", "bore_sim", "bore_bringup", "bore_tools")
#: the project's interface packages (ament_cmake, no Python sources of their own)
INTERFACES = ("bore_msgs",)
PROJECT = (*PACKAGES, *INTERFACES)


def _module_files(pkg: str) -> dict[str, Path]:
    root = SRC / pkg
    files = sorted((root / pkg).rglob("*.py"))
    return {".".join(f.relative_to(root).with_suffix("").parts): f for f in files}


def _imported(path: Path, module: str) -> set[str]:
    """Every module name ``path`` imports, anywhere in it (relative imports resolved)."""
    names: set[str] = set()
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                parts = parts[: len(parts) - node.level + 1]
                base = ".".join([*parts, base] if base else parts)
            names.add(base)
            names.update(f"{base}.{a.name}" for a in node.names)  # `from pkg import module`
        elif (
            isinstance(node, ast.Call)
            and getattr(node.func, "attr", getattr(node.func, "id", "")) == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
        ):
            names.add(node.args[0].value)
    return names


@cache
def _graph(pkg: str) -> dict[str, tuple[set[str], set[str]]]:
    """module -> (the modules of its own package it imports, the other project packages it imports)."""
    files = _module_files(pkg)
    graph = {}
    for module, path in files.items():
        names = _imported(path, module)
        own = {n for n in names if n in files and n != module}
        foreign = {n.split(".")[0] for n in names} & set(PROJECT) - {pkg}
        graph[module] = (own, foreign)
    return graph


@cache
def _rule(pkg: str) -> tuple[frozenset[str], dict[str, frozenset[str]]]:
    """(the packages the docstring allows, module -> the packages it may also import)."""
    doc = ast.get_docstring(ast.parse((SRC / pkg / pkg / "__init__.py").read_text())) or ""
    text = " ".join(doc.split())
    sentence = re.search(r"May import (.*?)(?:\.|;|:)(?:\s|$)", text)
    assert sentence, f"{pkg}/__init__.py: its docstring does not say what it may import ('May import ...')"
    allowed = frozenset(re.findall(r"\bbore_\w+", sentence.group(1))) & set(PROJECT)
    extra: dict[str, set[str]] = {}
    for also, modules in re.findall(r"may also import (bore_\w+): (.*?)(?:;|\.)(?:\s|$)", text):
        for module in re.findall(r"``(bore_[\w.]+)``", modules):
            extra.setdefault(module, set()).add(also)
    return allowed, {m: frozenset(s) for m, s in extra.items()}


def _reach(pkg: str, module: str) -> dict[str, list[str]]:
    """The other packages ``module`` reaches through its own package's modules, each with one path."""
    graph = _graph(pkg)
    found: dict[str, list[str]] = {}
    seen = {module}
    stack = [[module]]
    while stack:
        path = stack.pop()
        own, foreign = graph[path[-1]]
        for p in foreign:
            found.setdefault(p, path)
        for m in sorted(own - seen):
            seen.add(m)
            stack.append([*path, m])
    return found


def _exec_depends(pkg: str) -> set[str]:
    return {e.text for e in ET.parse(SRC / pkg / "package.xml").getroot().iter("exec_depend") if e.text}


@pytest.mark.parametrize("pkg", PACKAGES)
def test_every_module_imports_only_what_its_package_may(pkg: str) -> None:
    allowed, extra = _rule(pkg)
    graph = _graph(pkg)
    unknown = set(extra) - set(graph)
    assert not unknown, f"{pkg}/__init__.py names modules that do not exist: {sorted(unknown)}"
    problems = []
    for module in graph:
        may = allowed | extra.get(module, frozenset())
        for other, path in sorted(_reach(pkg, module).items()):
            if other not in may:
                rule = ", ".join(sorted(may)) or "none"
                problems.append(f"{' -> '.join(path)} imports {other} (may import: {rule})")
    assert problems == [], "\n".join(problems)


def test_the_order_has_no_circle_and_the_simulator_no_controller() -> None:
    """Each package may import only packages below it; no module of bore_sim (the simulator node, the
    plant, the recording) reaches bore_control or bore_bringup, and none is above bore_sim's rule."""
    for i, pkg in enumerate(PACKAGES):
        allowed, _extra = _rule(pkg)
        above = set(PACKAGES[i:])
        assert not allowed & above, f"{pkg} may import {allowed & above}, which are not below it"
    assert _rule("bore_common")[0] <= {"bore_description", *INTERFACES}
    allowed, extra = _rule("bore_sim")
    assert allowed == {"bore_common", "bore_description", *INTERFACES}, allowed
    assert extra == {}, f"bore_sim/__init__.py lets modules above its rule: {sorted(extra)}"
    for module in _graph("bore_sim"):
        reached = _reach("bore_sim", module)
        for upper in ("bore_control", "bore_bringup", "bore_tools"):
            assert upper not in reached, f"{' -> '.join(reached[upper])} imports {upper}"


@pytest.mark.parametrize("pkg", PACKAGES)
def test_package_xml_declares_what_the_package_imports(pkg: str) -> None:
    """Every project package a module imports is an exec_depend, and none is a package above it."""
    above = set(PACKAGES[PACKAGES.index(pkg) + 1 :])
    imported = set().union(*(foreign for _own, foreign in _graph(pkg).values()))
    missing = imported - _exec_depends(pkg)
    assert not missing, f"{pkg}/package.xml lacks <exec_depend> on {sorted(missing)}"
    assert not imported & above, f"{pkg} imports {sorted(imported & above)}, above it"
    circle = _exec_depends(pkg) & above
    assert not circle, f"{pkg}/package.xml depends on {sorted(circle)}, above it"


def test_interface_packages_hold_interfaces_only() -> None:
    for pkg in INTERFACES:
        assert not list((SRC / pkg).rglob("*.py")), f"{pkg} holds Python sources"
        root = ET.parse(SRC / pkg / "package.xml").getroot()
        assert root.find("export/build_type").text == "ament_cmake"
