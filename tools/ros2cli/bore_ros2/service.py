"""``ros2 service list|call``, in ros2service's shape."""

from __future__ import annotations

import argparse
import math
from typing import Any

from . import convert
from .common import add_strategy_args, expand_topic, graph, print_names_and_types


def cmd_service_list(args: argparse.Namespace) -> int | str:
    with graph() as g:
        g.spin_for(args.spin_time)
        services = g.node.get_service_names_and_types()
    return print_names_and_types(
        services,
        include_hidden=args.include_hidden_services,
        count=args.count_services,
        show_types=args.show_types,
    )


def cmd_service_call(args: argparse.Namespace) -> int | str:
    import yaml

    try:
        srv = convert.get_interface(args.service_type, kind="srv")
        if not hasattr(srv, "Request"):
            raise convert.InvalidType(args.service_type)
    except convert.InvalidType:
        return "The passed service type is invalid"
    try:
        values = yaml.safe_load(args.values) if args.values else {}
    except yaml.YAMLError as exc:
        return f"The passed value needs to be a dictionary in YAML format: {exc}"
    request = srv.Request()
    try:
        convert.set_fields(request, values or {})
    except (ValueError, TypeError, AssertionError, AttributeError) as exc:
        return f"Failed to populate field: {exc}"
    name = expand_topic(args.service_name)
    with graph() as g:
        client = g.node.create_client(srv, name)
        if not client.service_is_ready():
            if not g.spin_for(args.spin_time, until=client.service_is_ready):
                print("waiting for service to become available...", flush=True)
                g.spin_for(math.inf, until=client.service_is_ready)
        period = 1.0 / args.rate if args.rate else None
        while True:
            print(f"requester: making request: {request!r}\n", flush=True)
            future = client.call_async(request)
            g.spin_for(math.inf, until=future.done)
            print("response:", flush=True)
            print(f"{future.result()!r}\n", flush=True)
            if period is None:
                return 0
            g.spin_for(period)


def add_parser(commands: Any) -> tuple[Any, Any]:
    """The ``service`` command and its verbs."""
    service = commands.add_parser("service", help="Various service related sub-commands")
    sverbs = service.add_subparsers(title="Commands", dest="verb", metavar="verb")
    p = sverbs.add_parser("list", help="Output a list of available services")
    add_strategy_args(p)
    p.add_argument("-t", "--show-types", action="store_true", help="Additionally show the service type")
    p.add_argument("-c", "--count-services", action="store_true", help="Only display the number of services")
    p.add_argument("--include-hidden-services", action="store_true", help="Consider hidden services as well")
    p.set_defaults(func=cmd_service_list)
    p = sverbs.add_parser("call", help="Call a service")
    add_strategy_args(p)
    p.add_argument("service_name", help="Name of the ROS service to call to (e.g. '/add_two_ints')")
    p.add_argument("service_type", help="Type of the ROS service (e.g. 'std_srvs/srv/Empty')")
    p.add_argument(
        "values", nargs="?", default="{}", help="Values to fill the service request with in YAML format"
    )
    p.add_argument("-r", "--rate", type=float, default=None, help="Repeat the call at a specific rate in Hz")
    p.set_defaults(func=cmd_service_call)
    return service, sverbs
