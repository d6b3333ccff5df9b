"""``ros2 interface show|package``: the files in ``share/<package>/msg|srv|action``, as ros2interface
shows them (nested types expanded, also in the parts of a service or an action)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from ament_index_python.packages import PackageNotFoundError, get_package_share_directory

PRIMITIVES = {
    "bool",
    "byte",
    "char",
    "float32",
    "float64",
    "int8",
    "uint8",
    "int16",
    "uint16",
    "int32",
    "uint32",
    "int64",
    "uint64",
    "string",
    "wstring",
    "float",
    "double",
    "octet",
}


def _interface_file(type_name: str) -> Path | str:
    parts = type_name.split("/")
    if len(parts) == 2:
        parts = [parts[0], "msg", parts[1]]
    if len(parts) != 3 or not all(parts):
        return f"Invalid name '{type_name}'. Expected three parts separated by '/'"
    package, kind, name = parts
    try:
        share = Path(get_package_share_directory(package))
    except PackageNotFoundError:
        return f"Unknown package '{package}'"
    path = share / kind / f"{name}.{kind}"
    if not path.is_file():
        return f"Could not find the interface '{share / kind / (name + '.idl')}'"
    return path


def _nested_type(token: str, package: str) -> str | None:
    """The interface a field type names, or None for primitives ('float64[2]', 'string<=5' ...)."""
    base = token.split("[")[0].split("<=")[0]
    if base in PRIMITIVES:
        return None
    if "/" in base:
        pkg, name = base.split("/", 1)
        return f"{pkg}/msg/{name.split('/')[-1]}"
    if base == "Header":
        return "std_msgs/msg/Header"
    return f"{package}/msg/{base}"


def _show_lines(path: Path, package: str, depth: int, comments: bool) -> list[str]:
    return _section_lines(path.read_text().splitlines(), package, depth, comments)


def _section_lines(lines: list[str], package: str, depth: int, comments: bool) -> list[str]:
    """One message (or one part of a service or action): each field, nested types expanded below
    it one tab deeper, without their comments (as ros2interface prints them)."""
    out: list[str] = []
    for raw in lines:
        line = raw.rstrip()
        stripped = line.split("#", 1)[0].strip()
        if not comments:
            if not stripped:
                continue
            line = stripped
        out.append("\t" * depth + line)
        tokens = stripped.split()
        if len(tokens) >= 2 and "=" not in stripped:
            nested = _nested_type(tokens[0], package)
            if nested is not None:
                nested_path = _interface_file(nested)
                if isinstance(nested_path, Path):
                    out.extend(_show_lines(nested_path, nested.split("/")[0], depth + 1, False))
    return out


def cmd_interface_show(args: argparse.Namespace) -> int | str:
    path = _interface_file(args.type)
    if isinstance(path, str):
        return path
    package = args.type.split("/")[0]
    # A service has two parts (request, response), an action three (goal, result, feedback),
    # separated by "---"; each part is shown as a message is, its nested types expanded.
    parts: list[list[str]] = [[]]
    for line in path.read_text().splitlines():
        if line.strip() == "---" and path.suffix != ".msg":
            parts.append([])
        else:
            parts[-1].append(line)
    for i, part in enumerate(parts):
        if i:
            print("---")
        for line in _section_lines(part, package, 0, not args.no_comments):
            print(line)
    return 0


def cmd_interface_package(args: argparse.Namespace) -> int | str:
    try:
        share = Path(get_package_share_directory(args.package_name))
    except PackageNotFoundError:
        return f"Unknown package '{args.package_name}'"
    for kind in ("msg", "srv", "action"):
        for f in sorted((share / kind).glob(f"*.{kind}")):
            print(f"{args.package_name}/{kind}/{f.stem}")
    return 0


def add_parser(commands: Any) -> tuple[Any, Any]:
    """The ``interface`` command and its verbs."""
    interface = commands.add_parser("interface", help="Show information about ROS interfaces")
    iverbs = interface.add_subparsers(title="Commands", dest="verb", metavar="verb")
    p = iverbs.add_parser("show", help="Output the interface definition")
    p.add_argument("type", help="Show an interface definition (e.g. 'example_interfaces/msg/String')")
    p.add_argument("--no-comments", action="store_true", help="Show no comments or whitespace")
    p.set_defaults(func=cmd_interface_show)
    p = iverbs.add_parser("package", help="Output a list of available interface types within one package")
    p.add_argument("package_name", help="Package name")
    p.set_defaults(func=cmd_interface_package)
    return interface, iverbs
