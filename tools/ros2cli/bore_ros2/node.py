"""``ros2 node list``, in ros2node's shape."""

from __future__ import annotations

import argparse
from typing import Any

from .common import add_strategy_args, graph, is_hidden


def cmd_node_list(args: argparse.Namespace) -> int | str:
    with graph() as g:
        g.spin_for(args.spin_time)
        names = g.node.get_node_names_and_namespaces()
    full = sorted({(ns.rstrip("/") + "/" + n) for n, ns in names})
    if not args.all:
        full = [n for n in full if not is_hidden(n)]
    if args.count_nodes:
        print(len(full))
        return 0
    for n in full:
        print(n)
    return 0


def add_parser(commands: Any) -> tuple[Any, Any]:
    """The ``node`` command and its verbs."""
    node = commands.add_parser("node", help="Various node related sub-commands")
    nverbs = node.add_subparsers(title="Commands", dest="verb", metavar="verb")
    p = nverbs.add_parser("list", help="Output a list of available nodes")
    add_strategy_args(p)
    p.add_argument("-a", "--all", action="store_true", help="Display all nodes even hidden ones")
    p.add_argument(
        "-c", "--count-nodes", action="store_true", help="Only display the number of nodes discovered"
    )
    p.set_defaults(func=cmd_node_list)
    return node, nverbs
