"""Entry point of the ``ros2`` shim: argument parsing in ros2cli's shape and the verbs' implementations.

Errors are returned as strings, as ros2cli's verbs do: they are printed to stderr and the exit code is 1.
rclpy is imported only by the verbs that talk to the graph, so ``ros2 run`` and ``ros2 interface show``
start fast.
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from . import ament, convert
from . import param as param_verbs

# There is no ros2 daemon here: every call discovers the graph itself. Lists spin this long (s) ...
DEFAULT_SPIN_TIME = 1.0
# ... and a look-up of one topic's type or publishers waits up to this long, returning as soon as it is seen.
LOOKUP_TIME = 2.0
DEFAULT_TRUNCATE_LENGTH = 128


# ---------------------------------------------------------------- graph access


class Graph:
    """A hidden node and an executor, spun in short slices so Ctrl-C is handled promptly."""

    def __init__(self) -> None:
        _keep_stdout_for_output()
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        rclpy.init(args=[])
        self.node = rclpy.create_node(
            f"_ros2cli_{os.getpid()}", start_parameter_services=False, enable_rosout=False
        )
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)

    def spin_for(self, seconds: float, until: Callable[[], bool] | None = None) -> bool:
        """Spin up to ``seconds`` (forever if inf); True as soon as ``until()`` holds."""
        deadline = time.monotonic() + seconds
        while True:
            if until is not None and until():
                return True
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            self.executor.spin_once(timeout_sec=min(0.05, remaining))

    def topic_types(self, topic: str) -> list[str]:
        for name, types in self.node.get_topic_names_and_types():
            if name == topic:
                return list(types)
        return []

    def close(self) -> None:
        try:
            self.executor.shutdown(timeout_sec=0.5)
            self.node.destroy_node()
        finally:
            self.rclpy.try_shutdown()


def _keep_stdout_for_output() -> None:
    """Send native writes to fd 1 (Fast DDS logs its transport errors there, from its own thread) to
    stderr, so that stdout carries only the command's output (YAML of `topic echo` stays parseable)."""
    if getattr(_keep_stdout_for_output, "done", False):
        return
    _keep_stdout_for_output.done = True  # type: ignore[attr-defined]
    sys.stdout.flush()
    out_fd = os.dup(1)
    os.dup2(2, 1)
    sys.stdout = os.fdopen(out_fd, "w", buffering=1, encoding=sys.stdout.encoding, errors="replace")


@contextmanager
def graph() -> Iterator[Graph]:
    g = Graph()
    try:
        yield g
    finally:
        g.close()


def is_hidden(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("/"))


def expand_topic(name: str) -> str:
    return name if name.startswith("/") else "/" + name


def qos_from_args(args: argparse.Namespace, publishers: list[Any]) -> Any:
    """Subscription QoS: the user's choice, else matching what every discovered publisher offers."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if publishers:
        reliable = all(p.qos_profile.reliability == ReliabilityPolicy.RELIABLE for p in publishers)
        latched = all(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
    else:  # best effort + volatile matches any publisher that shows up later
        reliable, latched = False, False
    reliability = ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT
    durability = DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
    if args.qos_reliability:
        reliability = ReliabilityPolicy[args.qos_reliability.upper().replace("-", "_")]
    if args.qos_durability:
        durability = DurabilityPolicy[args.qos_durability.upper().replace("-", "_")]
    history = HistoryPolicy[(args.qos_history or "keep_last").upper()]
    return QoSProfile(history=history, depth=args.qos_depth, reliability=reliability, durability=durability)


def add_qos_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--qos-depth", type=int, default=10, help="Queue size setting to subscribe with")
    p.add_argument("--qos-history", choices=["keep_last", "keep_all", "system_default"], default=None)
    p.add_argument(
        "--qos-reliability",
        choices=["best_effort", "reliable", "system_default"],
        default=None,
        help="Quality of service reliability setting (default: match the publishers)",
    )
    p.add_argument(
        "--qos-durability",
        choices=["transient_local", "volatile", "system_default"],
        default=None,
        help="Quality of service durability setting (default: match the publishers)",
    )


def add_strategy_args(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--spin-time",
        type=float,
        default=None,
        help=f"Spin time in seconds to wait for discovery (default: {DEFAULT_SPIN_TIME} for lists, "
        f"up to {LOOKUP_TIME} for the look-up of one topic)",
    )
    p.add_argument(
        "--no-daemon", action="store_true", help="Accepted for ros2cli compatibility (no daemon here)"
    )
    p.add_argument("-s", "--use-sim-time", action="store_true", help="Accepted for ros2cli compatibility")


# ---------------------------------------------------------------- ros2 run


def cmd_run(args: argparse.Namespace) -> int | str:
    try:
        candidates = [p for p in ament.executables(args.package_name) if p.name == args.executable_name]
    except ament.PackageNotFound:
        return f"Package '{args.package_name}' not found"
    if not candidates:
        return "No executable found"
    if len(candidates) > 1:
        return "Multiple executables found:\n" + "\n".join(f"- {p}" for p in candidates)
    cmd = [str(candidates[0]), *args.argv]
    if args.prefix:
        cmd = shlex.split(args.prefix) + cmd
    sys.stdout.flush()
    sys.stderr.flush()
    # Replace this process: the node keeps the pid, so every signal reaches it unchanged.
    os.execvp(cmd[0], cmd)
    return 1  # not reached


# ---------------------------------------------------------------- ros2 topic


def cmd_topic_list(args: argparse.Namespace) -> int | str:
    with graph() as g:
        g.spin_for(args.spin_time)
        topics = sorted(g.node.get_topic_names_and_types())
    if not args.include_hidden_topics:
        topics = [(n, t) for n, t in topics if not is_hidden(n)]
    if args.count_topics:
        print(len(topics))
        return 0
    for name, types in topics:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def _resolve_type(g: Graph, topic: str, type_name: str | None, spin_time: float) -> type | str:
    if type_name is not None:
        try:
            return convert.get_interface(type_name)
        except convert.InvalidType:
            return "The passed message type is invalid"
    # Wait for a publisher, not just the topic name: discovery can show the topic through one of its
    # subscriptions first, and echo then found no publisher to take the QoS from (and warned that the
    # topic "does not appear to be published yet" while it was). A topic with subscriptions only still
    # resolves, after the wait.
    g.spin_for(spin_time, until=lambda: g.node.count_publishers(topic) > 0)
    found = bool(g.topic_types(topic))
    if not found:
        print(f"WARNING: topic [{topic}] does not appear to be published yet", flush=True)
        return "Could not determine the type for the passed topic"
    types = g.topic_types(topic)
    if len(types) > 1:
        return f"Cannot echo topic '{topic}', as it contains more than one type: [{', '.join(types)}]"
    try:
        return convert.get_interface(types[0])
    except convert.InvalidType:
        return f"The message type '{types[0]}' is invalid"


def cmd_topic_echo(args: argparse.Namespace) -> int | str:
    topic = expand_topic(args.topic_name)
    truncate = None if args.full_length else args.truncate_length
    with graph() as g:
        cls = _resolve_type(g, topic, args.message_type, args.spin_time)
        if isinstance(cls, str):
            return cls
        if args.message_type is not None:
            g.spin_for(args.spin_time, until=lambda: g.node.count_publishers(topic) > 0)
        if g.node.count_publishers(topic) > 0:
            # count_publishers and the publishers' QoS infos come from separate graph queries: give the
            # infos a moment to catch up rather than warn about a topic that is being published.
            g.spin_for(1.0, until=lambda: bool(g.node.get_publishers_info_by_topic(topic)))
        publishers = g.node.get_publishers_info_by_topic(topic)
        if not publishers:
            print(f"WARNING: topic [{topic}] does not appear to be published yet", flush=True)
        state: dict[str, Any] = {"received": 0, "error": None, "sub": None}

        def callback(msg: Any) -> None:
            if state["error"] is not None or (args.once and state["received"]):
                return
            value = msg
            if args.field:
                for part in args.field.split("."):
                    try:
                        value = getattr(value, part)
                    except AttributeError as exc:
                        state["error"] = f"Invalid field '{args.field}': {exc}"
                        return
            if args.field and not hasattr(value, "get_fields_and_field_types"):
                # ros2cli prints a selected non-message value raw, with str(), before any --csv:
                # fixed-size arrays as numpy prints them ("[249.84 250.15]"), strings untruncated.
                text = convert.value_to_text(value) + "\n---"
            elif args.csv:
                text = convert.message_to_csv(value, truncate_length=truncate)
            else:
                text = (
                    convert.message_to_yaml(
                        value,
                        truncate_length=truncate,
                        no_arr=args.no_arr,
                        no_str=args.no_str,
                        flow_style=args.flow_style,
                    )
                    + "---"
                )
            print(text, flush=True)
            state["received"] += 1

        def subscribe() -> None:
            if state["sub"] is not None:
                g.node.destroy_subscription(state["sub"])
            state["sub"] = g.node.create_subscription(
                cls, topic, callback, qos_from_args(args, g.node.get_publishers_info_by_topic(topic))
            )
            state["with_publishers"] = g.node.count_publishers(topic) > 0

        subscribe()
        last_check = time.monotonic()
        while True:
            g.executor.spin_once(timeout_sec=0.1)
            if state["error"] is not None:
                return state["error"]
            if args.once and state["received"]:
                return 0
            if not state["with_publishers"] and not state["received"] and time.monotonic() - last_check > 0.2:
                last_check = time.monotonic()
                if g.node.count_publishers(topic) > 0:
                    subscribe()  # match the QoS the publisher offers (e.g. transient local)


def cmd_topic_hz(args: argparse.Namespace) -> int | str:
    topic = expand_topic(args.topic_name)
    with graph() as g:
        if not g.spin_for(args.spin_time, until=lambda: bool(g.topic_types(topic))):
            print(f"WARNING: topic [{topic}] does not appear to be published yet", flush=True)
            g.spin_for(math.inf, until=lambda: bool(g.topic_types(topic)))
        try:
            cls = convert.get_interface(g.topic_types(topic)[0])
        except convert.InvalidType:
            return "The passed message type is invalid"
        stamps: list[float] = []

        def callback(_msg: Any) -> None:
            stamps.append(time.monotonic())
            if len(stamps) > args.window + 1:
                del stamps[0]

        qos = qos_from_args(args, g.node.get_publishers_info_by_topic(topic))
        g.node.create_subscription(cls, topic, callback, qos, raw=True)
        last_count = 0
        next_print = time.monotonic() + 1.0
        while True:
            g.executor.spin_once(timeout_sec=max(0.0, min(0.1, next_print - time.monotonic())))
            if time.monotonic() < next_print:
                continue
            next_print += 1.0
            if len(stamps) < 2 or len(stamps) == last_count and stamps[-1] < time.monotonic() - 1.0:
                if stamps:
                    print("no new messages", flush=True)
                continue
            last_count = len(stamps)
            deltas = [b - a for a, b in zip(stamps, stamps[1:], strict=False)]
            mean = sum(deltas) / len(deltas)
            std = math.sqrt(sum((d - mean) ** 2 for d in deltas) / len(deltas))
            print(
                f"average rate: {1.0 / mean:.3f}\n\tmin: {min(deltas):.3f}s max: {max(deltas):.3f}s "
                f"std dev: {std:.5f}s window: {len(stamps)}",
                flush=True,
            )


def cmd_topic_info(args: argparse.Namespace) -> int | str:
    topic = expand_topic(args.topic_name)
    with graph() as g:
        if not g.spin_for(args.spin_time, until=lambda: bool(g.topic_types(topic))):
            return f"Unknown topic '{topic}'"
        g.spin_for(0.2)  # let the remaining endpoints of a just-discovered topic arrive
        if args.verbose:
            # A fresh process can learn of an endpoint before the node that owns it (the node name
            # then reads _NODE_NAME_UNKNOWN_); give the participant data a moment to follow.
            g.spin_for(
                2.0,
                until=lambda: all(
                    i.node_name != "_NODE_NAME_UNKNOWN_"
                    for i in (
                        *g.node.get_publishers_info_by_topic(topic),
                        *g.node.get_subscriptions_info_by_topic(topic),
                    )
                ),
            )
        types = g.topic_types(topic)
        end = "\n\n" if args.verbose else "\n"
        print(f"Type: {', '.join(types)}", end=end)
        print(f"Publisher count: {g.node.count_publishers(topic)}", end=end)
        if args.verbose:
            for info in g.node.get_publishers_info_by_topic(topic):
                print(info, end=end)
        print(f"Subscription count: {g.node.count_subscribers(topic)}", end=end)
        if args.verbose:
            for info in g.node.get_subscriptions_info_by_topic(topic):
                print(info, end=end)
    return 0


def cmd_topic_pub(args: argparse.Namespace) -> int | str:
    import yaml

    topic = expand_topic(args.topic_name)
    try:
        cls = convert.get_interface(args.message_type)
    except convert.InvalidType:
        return "The passed message type is invalid"
    try:
        values = yaml.safe_load(args.values) if args.values else {}
    except yaml.YAMLError as exc:
        return f"The passed value needs to be a dictionary in YAML format: {exc}"
    if values is None:
        values = {}
    if not isinstance(values, dict):
        return "The passed value needs to be a dictionary in YAML format"
    msg = cls()
    try:
        convert.set_fields(msg, values)
    except (ValueError, TypeError, AssertionError, AttributeError) as exc:
        return f"Failed to populate field: {exc}"
    times = 1 if args.once else args.times
    wait = args.wait_matching_subscriptions
    if wait is None:
        wait = 1 if times else 0
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    qos = QoSProfile(
        depth=args.qos_depth,
        reliability=ReliabilityPolicy[(args.qos_reliability or "reliable").upper()],
        durability=DurabilityPolicy[(args.qos_durability or "volatile").upper()],
    )
    with graph() as g:
        pub = g.node.create_publisher(cls, topic, qos)
        if wait:
            g.spin_for(max(args.spin_time, 5.0), until=lambda: pub.get_subscription_count() >= wait)
        print("publisher: beginning loop", flush=True)
        count = 0
        period = 1.0 / args.rate if args.rate > 0 else math.inf
        while True:
            count += 1
            print(f"publishing #{count}: {msg!r}\n", flush=True)
            pub.publish(msg)
            if times and count >= times:
                g.spin_for(args.keep_alive)
                return 0
            g.spin_for(period)


# ---------------------------------------------------------------- ros2 node / service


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


def cmd_service_list(args: argparse.Namespace) -> int | str:
    with graph() as g:
        g.spin_for(args.spin_time)
        services = sorted(g.node.get_service_names_and_types())
    if not args.include_hidden_services:
        services = [(n, t) for n, t in services if not is_hidden(n)]
    if args.count_services:
        print(len(services))
        return 0
    for name, types in services:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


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


# ---------------------------------------------------------------- ros2 interface / pkg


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
        share = ament.share_dir(package)
    except ament.PackageNotFound:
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
    out: list[str] = []
    for raw in path.read_text().splitlines():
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
    if path.suffix != ".msg":  # services and actions: sections separated by ---
        print(
            path.read_text().rstrip("\n")
            if not args.no_comments
            else "\n".join(
                ln.split("#", 1)[0].rstrip()
                for ln in path.read_text().splitlines()
                if ln.split("#", 1)[0].strip() or ln.strip() == "---"
            )
        )
        return 0
    for line in _show_lines(path, package, 0, not args.no_comments):
        print(line)
    return 0


def cmd_interface_package(args: argparse.Namespace) -> int | str:
    try:
        share = ament.share_dir(args.package_name)
    except ament.PackageNotFound:
        return f"Unknown package '{args.package_name}'"
    for kind in ("msg", "srv", "action"):
        for f in sorted((share / kind).glob(f"*.{kind}")):
            print(f"{args.package_name}/{kind}/{f.stem}")
    return 0


def cmd_pkg_list(_args: argparse.Namespace) -> int | str:
    for name in sorted(ament.packages()):
        print(name)
    return 0


def cmd_pkg_prefix(args: argparse.Namespace) -> int | str:
    try:
        print(ament.package_prefix(args.package_name))
    except ament.PackageNotFound:
        return "Package not found"
    return 0


def cmd_pkg_executables(args: argparse.Namespace) -> int | str:
    names = [args.package_name] if args.package_name else sorted(ament.packages())
    for pkg in names:
        try:
            exes = ament.executables(pkg)
        except ament.PackageNotFound:
            return "Package not found"
        for exe in exes:
            print(f"{pkg} {exe.name}")
    return 0


# ---------------------------------------------------------------- parser


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ros2",
        description="ros2 is an extensible command-line tool for ROS 2. (The bore propagator project's "
        "shim for PyPI-wheel installs; a real ros2cli is used instead when one is installed.)",
    )
    commands = parser.add_subparsers(
        title="Commands", dest="command", metavar="Call `ros2 <command> -h` for more detailed usage."
    )

    run = commands.add_parser("run", help="Run a package specific executable")
    run.add_argument("--prefix", help="Prefix command, which should go before the executable")
    run.add_argument("package_name", help="Name of the ROS package")
    run.add_argument("executable_name", help="Name of the executable")
    run.add_argument("argv", nargs=argparse.REMAINDER, help="Pass arbitrary arguments to the executable")
    run.set_defaults(func=cmd_run)

    topic = commands.add_parser("topic", help="Various topic related sub-commands")
    tverbs = topic.add_subparsers(title="Commands", dest="verb", metavar="verb")
    p = tverbs.add_parser("list", help="Output a list of available topics")
    add_strategy_args(p)
    p.add_argument("-t", "--show-types", action="store_true", help="Additionally show the topic type")
    p.add_argument(
        "-c", "--count-topics", action="store_true", help="Only display the number of topics discovered"
    )
    p.add_argument("--include-hidden-topics", action="store_true", help="Consider hidden topics as well")
    p.set_defaults(func=cmd_topic_list)

    p = tverbs.add_parser("echo", help="Output messages from a topic")
    add_strategy_args(p)
    add_qos_args(p)
    p.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument("message_type", nargs="?", help="Type of the ROS message (e.g. 'std_msgs/msg/String')")
    p.add_argument("--csv", action="store_true", help="Output all recursive fields separated by commas")
    p.add_argument("--field", help="Echo a selected field of a message, e.g. 'header.stamp'")
    p.add_argument(
        "-f", "--full-length", action="store_true", help="Output all elements for arrays and strings"
    )
    p.add_argument(
        "-l",
        "--truncate-length",
        type=int,
        default=DEFAULT_TRUNCATE_LENGTH,
        help="The length to truncate arrays, bytes, and strings to (default: 128)",
    )
    p.add_argument("--no-arr", action="store_true", help="Don't print array fields of messages")
    p.add_argument("--no-str", action="store_true", help="Don't print string fields of messages")
    p.add_argument("--flow-style", action="store_true", help="Print collections in the block style")
    p.add_argument("--once", action="store_true", help="Print the first message received and then exit")
    p.set_defaults(func=cmd_topic_echo)

    p = tverbs.add_parser("hz", help="Print the average publishing rate to screen")
    add_strategy_args(p)
    add_qos_args(p)
    p.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument("-w", "--window", type=int, default=10000, help="window size, in # of messages")
    p.set_defaults(func=cmd_topic_hz)

    p = tverbs.add_parser("info", help="Print information about a topic")
    add_strategy_args(p)
    p.add_argument("topic_name", help="Name of the ROS topic to get info (e.g. '/chatter')")
    p.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        help="Prints detailed information like the node name, node namespace, topic type, GUID and QoS",
    )
    p.set_defaults(func=cmd_topic_info)

    p = tverbs.add_parser("pub", help="Publish a message to a topic")
    add_strategy_args(p)
    add_qos_args(p)
    p.add_argument("topic_name", help="Name of the ROS topic to publish to (e.g. '/chatter')")
    p.add_argument("message_type", help="Type of the ROS message (e.g. 'std_msgs/String')")
    p.add_argument("values", nargs="?", default="{}", help="Values to fill the message with in YAML format")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="Publishing rate in Hz (default: 1)")
    p.add_argument("-1", "--once", action="store_true", help="Publish one message and exit")
    p.add_argument("-t", "--times", type=int, default=0, help="Publish this number of times and then exit")
    p.add_argument(
        "-w",
        "--wait-matching-subscriptions",
        type=int,
        default=None,
        help="Wait until finding the specified number of matching subscriptions",
    )
    p.add_argument("--keep-alive", type=float, default=0.1, help="Keep publishing node alive for N seconds")
    p.set_defaults(func=cmd_topic_pub)

    node = commands.add_parser("node", help="Various node related sub-commands")
    nverbs = node.add_subparsers(title="Commands", dest="verb", metavar="verb")
    p = nverbs.add_parser("list", help="Output a list of available nodes")
    add_strategy_args(p)
    p.add_argument("-a", "--all", action="store_true", help="Display all nodes even hidden ones")
    p.add_argument(
        "-c", "--count-nodes", action="store_true", help="Only display the number of nodes discovered"
    )
    p.set_defaults(func=cmd_node_list)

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

    interface = commands.add_parser("interface", help="Show information about ROS interfaces")
    iverbs = interface.add_subparsers(title="Commands", dest="verb", metavar="verb")
    p = iverbs.add_parser("show", help="Output the interface definition")
    p.add_argument("type", help="Show an interface definition (e.g. 'example_interfaces/msg/String')")
    p.add_argument("--no-comments", action="store_true", help="Show no comments or whitespace")
    p.set_defaults(func=cmd_interface_show)
    p = iverbs.add_parser("package", help="Output a list of available interface types within one package")
    p.add_argument("package_name", help="Package name")
    p.set_defaults(func=cmd_interface_package)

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

    param, paverbs = param_verbs.add_parser(commands, add_strategy_args)

    for sub, verbs in (
        (topic, tverbs),
        (param, paverbs),
        (node, nverbs),
        (service, sverbs),
        (interface, iverbs),
        (pkg, pverbs),
    ):
        sub.set_defaults(func=None, verbs_parser=sub, verbs=verbs)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    if args.func is None:  # command without a verb, like `ros2 topic`
        args.verbs_parser.print_help()
        return 0
    if getattr(args, "spin_time", 0) is None:
        args.spin_time = DEFAULT_SPIN_TIME if args.verb == "list" else LOOKUP_TIME
    try:
        rc = args.func(args)
    except KeyboardInterrupt:
        return 0
    except BrokenPipeError:  # e.g. `ros2 topic echo /x | head`
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except Exception as exc:
        if type(exc).__name__ == "ExternalShutdownException":  # rclpy shut down by SIGINT/SIGTERM
            return 0
        raise
    if isinstance(rc, str):
        print(rc, file=sys.stderr)
        return 1
    return int(rc or 0)
