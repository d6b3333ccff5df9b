"""``ros2 param list|get|set|describe|dump``: the parameter services of running nodes, in ros2param's shape.

Each verb calls the rcl_interfaces services every rclpy node offers (``<node>/list_parameters``,
``get_parameters``, ``set_parameters``, ``describe_parameters``) and prints what ros2param prints.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

# rcl_interfaces/msg/ParameterType values, and the names ros2param prints for them.
_TYPE_NAMES = {
    0: "not set",
    1: "boolean",
    2: "integer",
    3: "double",
    4: "string",
    5: "byte array",
    6: "boolean array",
    7: "integer array",
    8: "double array",
    9: "string array",
}
_GET_LABELS = {
    1: "Boolean value is:",
    2: "Integer value is:",
    3: "Double value is:",
    4: "String value is:",
    5: "Byte values are:",
    6: "Boolean values are:",
    7: "Integer values are:",
    8: "Double values are:",
    9: "String values are:",
}


def _node_name(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def parameter_value(value: Any) -> Any:
    """The Python value of an rcl_interfaces/msg/ParameterValue (None when not set)."""
    t = value.type
    fields = {
        1: "bool_value",
        2: "integer_value",
        3: "double_value",
        4: "string_value",
        5: "byte_array_value",
        6: "bool_array_value",
        7: "integer_array_value",
        8: "double_array_value",
        9: "string_array_value",
    }
    if t not in fields:
        return None
    v = getattr(value, fields[t])
    return list(v) if t >= 5 else v


def _call(g: Any, node: str, service: str, srv_type: Any, request: Any, timeout: float) -> Any | str:
    client = g.node.create_client(srv_type, f"{node}/{service}")
    try:
        wait = max(timeout, 5.0)  # no daemon: discovery of the service itself takes a moment
        if not g.spin_for(wait, until=client.service_is_ready):
            return f"Node not found: no {node}/{service} service within {wait:g} s"
        future = client.call_async(request)
        if not g.spin_for(max(timeout, 5.0), until=future.done):
            return f"{node}/{service}: no response within {max(timeout, 5.0):g} s"
        return future.result()
    finally:
        g.node.destroy_client(client)


def _list_names(g: Any, node: str, timeout: float) -> list[str] | str:
    from rcl_interfaces.srv import ListParameters

    response = _call(g, node, "list_parameters", ListParameters, ListParameters.Request(), timeout)
    if isinstance(response, str):
        return response
    return sorted(response.result.names)


def _get_values(g: Any, node: str, names: list[str], timeout: float) -> list[Any] | str:
    from rcl_interfaces.srv import GetParameters

    response = _call(g, node, "get_parameters", GetParameters, GetParameters.Request(names=names), timeout)
    if isinstance(response, str):
        return response
    return list(response.values)


def _nodes_with_parameters(g: Any) -> list[str]:
    nodes = set()
    for name, types in g.node.get_service_names_and_types():
        if name.endswith("/list_parameters") and "rcl_interfaces/srv/ListParameters" in types:
            node = name[: -len("/list_parameters")]
            if not any(part.startswith("_") for part in node.split("/")):
                nodes.add(node)
    return sorted(nodes)


def cmd_param_list(args: argparse.Namespace) -> int | str:
    from .common import graph

    with graph() as g:
        if args.node_name:
            nodes = [_node_name(args.node_name)]
        else:
            g.spin_for(args.spin_time)
            nodes = _nodes_with_parameters(g)
        for node in nodes:
            names = _list_names(g, node, args.spin_time)
            if isinstance(names, str):
                if args.node_name:
                    return names
                continue
            if not args.node_name:
                print(f"{node}:")
            types: dict[str, int] = {}
            if args.param_type and names:
                values = _get_values(g, node, names, args.spin_time)
                if not isinstance(values, str):
                    types = {n: v.type for n, v in zip(names, values, strict=False)}
            for name in names:
                if args.filter and args.filter not in name:
                    continue
                suffix = f" (type: {_TYPE_NAMES.get(types[name], '?')})" if name in types else ""
                print(f"  {name}{suffix}")
    return 0


def cmd_param_get(args: argparse.Namespace) -> int | str:
    from .common import graph

    node = _node_name(args.node_name)
    with graph() as g:
        values = _get_values(g, node, [args.parameter_name], args.spin_time)
    if isinstance(values, str):
        return values
    if not values or values[0].type == 0:
        return "Parameter not set."
    v = values[0]
    value = parameter_value(v)
    if isinstance(value, bool):
        text = str(value)
    elif isinstance(value, float):
        text = repr(value) if math.isfinite(value) else str(value)
    else:
        text = str(value)
    print(text if args.hide_type else f"{_GET_LABELS[v.type]} {text}")
    return 0


def cmd_param_describe(args: argparse.Namespace) -> int | str:
    from rcl_interfaces.srv import DescribeParameters

    from .common import graph

    node = _node_name(args.node_name)
    with graph() as g:
        response = _call(
            g,
            node,
            "describe_parameters",
            DescribeParameters,
            DescribeParameters.Request(names=list(args.parameter_names)),
            args.spin_time,
        )
    if isinstance(response, str):
        return response
    for d in response.descriptors:
        print(f"Parameter name: {d.name}")
        print(f"  Type: {_TYPE_NAMES.get(d.type, '?')}")
        if d.description:
            print(f"  Description: {d.description}")
        constraints = []
        if d.read_only:
            constraints.append("    Read only: true")
        for r in d.floating_point_range:
            constraints += [f"    Min value: {r.from_value}", f"    Max value: {r.to_value}"]
            if r.step:
                constraints.append(f"    Step: {r.step}")
        for r in d.integer_range:
            constraints += [f"    Min value: {r.from_value}", f"    Max value: {r.to_value}"]
            if r.step:
                constraints.append(f"    Step: {r.step}")
        if d.additional_constraints:
            constraints.append(f"    {d.additional_constraints}")
        if constraints:
            print("  Constraints:")
            for line in constraints:
                print(line)
    return 0


def cmd_param_dump(args: argparse.Namespace) -> int | str:
    import yaml

    from .common import graph

    node = _node_name(args.node_name)
    with graph() as g:
        names = _list_names(g, node, args.spin_time)
        if isinstance(names, str):
            return names
        values = _get_values(g, node, names, args.spin_time) if names else []
    if isinstance(values, str):
        return values
    params = {n: parameter_value(v) for n, v in zip(names, values, strict=False)}
    text = yaml.safe_dump({node: {"ros__parameters": params}}, sort_keys=True, default_flow_style=False)
    print(text, end="")
    return 0


def cmd_param_set(args: argparse.Namespace) -> int | str:
    import yaml
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    from .common import graph

    node = _node_name(args.node_name)
    try:
        value = yaml.safe_load(args.value)
    except yaml.YAMLError:
        value = args.value
    pv = ParameterValue()
    if isinstance(value, bool):
        pv.type, pv.bool_value = ParameterType.PARAMETER_BOOL, value
    elif isinstance(value, int):
        pv.type, pv.integer_value = ParameterType.PARAMETER_INTEGER, value
    elif isinstance(value, float):
        pv.type, pv.double_value = ParameterType.PARAMETER_DOUBLE, value
    else:
        pv.type, pv.string_value = ParameterType.PARAMETER_STRING, str(args.value)
    request = SetParameters.Request(parameters=[Parameter(name=args.parameter_name, value=pv)])
    with graph() as g:
        response = _call(g, node, "set_parameters", SetParameters, request, args.spin_time)
    if isinstance(response, str):
        return response
    result = response.results[0]
    # As ros2param: the outcome with the node's reason; a refusal goes to stderr, and the exit
    # code is 0 either way (the call itself worked).
    text = "Set parameter successful" if result.successful else "Setting parameter failed"
    if result.reason:
        text += ": " + result.reason
    print(text, file=sys.stdout if result.successful else sys.stderr)
    return 0


def add_parser(commands: Any, add_strategy_args: Any) -> tuple[Any, Any]:
    """The ``param`` command and its verbs, in ros2param's shape."""
    param = commands.add_parser("param", help="Various param related sub-commands")
    verbs = param.add_subparsers(title="Commands", dest="verb", metavar="verb")
    p = verbs.add_parser("list", help="Output a list of available parameters")
    add_strategy_args(p)
    p.add_argument("node_name", nargs="?", help="Name of the ROS node")
    p.add_argument("--param-type", action="store_true", help="Print parameter types with parameter names")
    p.add_argument("--filter", help="Only list parameters whose name contains this text")
    p.set_defaults(func=cmd_param_list)
    p = verbs.add_parser("get", help="Get parameter")
    add_strategy_args(p)
    p.add_argument("node_name", help="Name of the ROS node")
    p.add_argument("parameter_name", help="Name of the parameter")
    p.add_argument("--hide-type", action="store_true", help="Hide the type information")
    p.set_defaults(func=cmd_param_get)
    p = verbs.add_parser("set", help="Set parameter")
    add_strategy_args(p)
    p.add_argument("node_name", help="Name of the ROS node")
    p.add_argument("parameter_name", help="Name of the parameter")
    p.add_argument("value", help="Value of the parameter")
    p.set_defaults(func=cmd_param_set)
    p = verbs.add_parser("describe", help="Show descriptive information about declared parameters")
    add_strategy_args(p)
    p.add_argument("node_name", help="Name of the ROS node")
    p.add_argument("parameter_names", nargs="+", help="Names of the parameters")
    p.set_defaults(func=cmd_param_describe)
    p = verbs.add_parser("dump", help="Show all of the parameters of a node in a YAML file format")
    add_strategy_args(p)
    p.add_argument("node_name", help="Name of the ROS node")
    p.set_defaults(func=cmd_param_dump)
    return param, verbs
