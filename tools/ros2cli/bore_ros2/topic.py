"""``ros2 topic list|echo|hz|info|pub``, in ros2topic's shape."""

from __future__ import annotations

import argparse
import math
import time
from typing import Any

from . import convert
from .common import (
    Graph,
    add_qos_args,
    add_strategy_args,
    expand_topic,
    graph,
    print_names_and_types,
    qos_from_args,
)

DEFAULT_TRUNCATE_LENGTH = 128


def cmd_topic_list(args: argparse.Namespace) -> int | str:
    with graph() as g:
        g.spin_for(args.spin_time)
        topics = g.node.get_topic_names_and_types()
    return print_names_and_types(
        topics, include_hidden=args.include_hidden_topics, count=args.count_topics, show_types=args.show_types
    )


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


def add_parser(commands: Any) -> tuple[Any, Any]:
    """The ``topic`` command and its verbs."""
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
    return topic, tverbs
