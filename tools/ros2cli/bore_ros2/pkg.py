"""``ros2 pkg list|prefix|executables``: ament index look-ups, as ros2pkg does them."""

from __future__ import annotations

import argparse
from typing import Any

from ament_index_python.packages import PackageNotFoundError, get_package_prefix, get_packages_with_prefixes


def cmd_pkg_list(_args: argparse.Namespace) -> int | str:
    for name in sorted(get_packages_with_prefixes()):
        print(name)
    return 0


def cmd_pkg_prefix(args: argparse.Namespace) -> int | str:
    try:
        print(get_package_prefix(args.package_name))
    except PackageNotFoundError:
        return "Package not found"
    return 0


def cmd_pkg_executables(args: argparse.Namespace) -> int | str:
    from bore_bringup.processes import package_executables

    names = [args.package_name] if args.package_name else sorted(get_packages_with_prefixes())
    for pkg in names:
        try:
            exes = package_executables(pkg)
        except PackageNotFoundError:
            return "Package not found"
        for exe in exes:
            print(f"{pkg} {exe.name}")
    return 0


def add_parser(commands: Any) -> tuple[Any, Any]:
    """The ``pkg`` command and its verbs."""
    pkg = commands.add_parser("pkg", help="Various package related sub-commands")
    pverbs = pkg.add_subparsers(title="Commands", dest="verb", metavar="verb")
    p = pverbs.add_parser("list", help="Output a list of available packages")
    p.set_defaults(func=cmd_pkg_list)
    p = pverbs.add_parser("prefix", help="Output the prefix path of a package")
    p.add_argument("package_name", help="The package name")
    p.set_defaults(func=cmd_pkg_prefix)
    p = pverbs.add_parser("executables", help="Output a list of package specific executables")
    p.add_argument("package_name", nargs="?", help="The package name")
    p.set_defaults(func=cmd_pkg_executables)
    return pkg, pverbs
