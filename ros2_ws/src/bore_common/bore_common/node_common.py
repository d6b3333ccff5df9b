"""The node toolkit of the project's nodes: validated parameters, main(), lean entities, the executor
choice.

For the ``*_node.py`` modules of bore_control and bore_sim and the recorder (it imports rclpy); the
pure cores never import it. The QoS profiles are in :mod:`bore_common.qos`; the module controllers'
lockstep base is :class:`bore_control.lockstep_controller.LockstepController`.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from collections.abc import Callable
from typing import Any

import rclpy
import rclpy.executors
from bore_description.params import ParameterError, describe_range, in_range, value_range
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.node import Node

from bore_common.qos import LATCHED_QOS

#: Seconds between two warnings of the same kind (NaN inputs, activation timeouts).
WARN_THROTTLE = 5.0


def no_pub_events() -> PublisherEventCallbacks:
    """Publisher event callbacks with rclpy's defaults off (no QoS event handlers in the wait set).

    rclpy's executors rebuild the wait set over every entity at each wake-up; each default handler
    (incompatible QoS, incompatible type) is one more entity per publisher and subscription, and in
    the lockstep graph nothing reacts to those events (the topics and QoS are fixed by DESIGN.md).
    """
    return PublisherEventCallbacks(use_default_callbacks=False)


def no_sub_events() -> SubscriptionEventCallbacks:
    """Subscription event callbacks with rclpy's defaults off (see :func:`no_pub_events`)."""
    return SubscriptionEventCallbacks(use_default_callbacks=False)


def lean_node(node: Node) -> None:
    """Remove the QoS event handlers rclpy gave the node's own /parameter_events publisher."""
    pub = getattr(node, "_parameter_event_publisher", None)
    handlers = list(getattr(pub, "event_handlers", None) or ())
    for handler in handlers:
        try:
            node.remove_waitable(handler)
        except ValueError:
            continue
        handler.destroy()
    if handlers:
        pub.event_handlers = []


def seconds_range(hi: float = 3600.0) -> dict:
    """Parameter range (0, hi] of a timeout or a wait, in seconds."""
    return value_range(0.0, hi, lo_open=True)


class ConfigurationError(ValueError):
    """A node parameter is of the wrong type or out of range (the message names both)."""


def declare(
    node: Node,
    name: str,
    default: Any,
    description: str,
    meta: dict | None = None,
    choices: tuple[str, ...] | None = None,
    read_only: bool = False,
) -> Any:
    """Declare a parameter with a descriptor (and range) and return its value, validated.

    ``read_only``: read once at start (``ros2 param set`` is refused rather than ignored).

    Raises ConfigurationError naming the parameter, its value and the valid range or type.
    """
    descriptor = ParameterDescriptor(description=description, read_only=read_only)
    if meta is not None:
        lo, hi = meta["lo"], meta["hi"]
        if isinstance(default, bool):
            pass
        elif isinstance(default, int):
            descriptor.integer_range = [
                IntegerRange(from_value=int(lo), to_value=int(min(hi, 2**62)), step=1)
            ]
        elif isinstance(default, float) and math.isfinite(lo) and math.isfinite(hi):
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)
            ]
        descriptor.additional_constraints = f"valid range {describe_range(meta)}"
    elif choices is not None:
        descriptor.additional_constraints = f"one of {', '.join(choices)}"
    kind = type(default).__name__
    try:
        value = node.declare_parameter(name, default, descriptor).value
    except ParameterException as exc:
        given = _override_value(node, name)
        hint = (
            f"valid range {describe_range(meta)}"
            if meta is not None
            else (f"valid values {', '.join(choices)}" if choices else f"expected {kind}")
        )
        raise ConfigurationError(
            f"parameter {name} = {given!r}: invalid ({type(exc).__name__}); expected {kind}, {hint}"
        ) from None
    if meta is not None and not isinstance(value, bool):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and in_range(value, meta)):
            raise ConfigurationError(
                f"parameter {name} = {value!r}: out of range, valid range {describe_range(meta)}"
            )
    if choices is not None and value not in choices:
        raise ConfigurationError(f"parameter {name} = {value!r}: unknown, valid values {', '.join(choices)}")
    return value


def _override_value(node: Node, name: str) -> Any:
    try:
        for param in node._parameter_overrides.values():
            if param.name == name:
                return param.value
    except AttributeError:
        pass
    return "?"


def declare_section(node: Node, section: Any, prefix: str = "", skip: tuple[str, ...] = ()) -> dict[str, Any]:
    """Declare one parameter per field of a config dataclass (defaults and ranges from it).

    Returns ``{field: value}`` for the fields whose value differs from the file's.
    """
    changes: dict[str, Any] = {}
    for f in dataclasses.fields(section):
        if f.name in skip:
            continue
        default = getattr(section, f.name)
        meta = dict(f.metadata) if f.metadata else None
        choices = meta.pop("choices", None) if meta else None
        value = declare(
            node,
            prefix + f.name,
            default,
            f"{type(section).__name__}.{f.name} (default from the file)",
            meta=meta or None,
            choices=choices,
        )
        if value != default:
            changes[f.name] = float(value) if isinstance(default, float) else value
    return changes


#: The simulator's simulation_interfaces state, latched and published on every change.
SIMULATION_STATE_TOPIC = "/sim/simulation_state"


class SimulationHold:
    """Whether the simulator holds the world (paused or stopped by its simulation_interfaces
    services): then no state for a while is expected, and the wall-time watchdogs must not fire.

    A simulator that dies while paused leaves no publisher behind: the hold ends with it, so the
    watchdogs see a lost simulator again."""

    def __init__(self, node: Node) -> None:
        from simulation_interfaces.msg import SimulationState

        self._held_states = (SimulationState.STATE_PAUSED, SimulationState.STATE_STOPPED)
        self._held = False
        self._sub = node.create_subscription(
            SimulationState,
            SIMULATION_STATE_TOPIC,
            self._on_state,
            LATCHED_QOS,
            event_callbacks=no_sub_events(),
        )

    def _on_state(self, msg: Any) -> None:
        self._held = msg.state in self._held_states

    @property
    def held(self) -> bool:
        if self._held and self._sub.get_publisher_count() == 0:
            self._held = False
        return self._held


def steady_clock() -> Clock:
    """A wall clock for timeouts that must run while sim time stands still."""
    return Clock(clock_type=ClockType.STEADY_TIME)


def all_finite(values: Any) -> bool:
    for v in values:
        if not math.isfinite(v):
            return False
    return True


_ACTIVATION_VALUES = (-1, 0, 1)


def activation_problem(msg: Any) -> str:
    """Why an Activation must not be acted on ("" if it is good): a gait state or a module activation
    out of its range would make a control law raise, a non-finite feed rate reach a speed limit."""
    from bore_common.gait_states import GaitState

    if msg.state not in GaitState._value2member_map_:
        return f"unknown state {msg.state}"
    for name in ("dpm", "fam", "bpm", "bam"):
        if getattr(msg, name) not in _ACTIVATION_VALUES:
            return f"{name} = {getattr(msg, name)} not in -1, 0, 1"
    if not (math.isfinite(msg.feed_rate) and msg.feed_rate >= 0.0):
        return f"feed_rate {msg.feed_rate!r} not finite and >= 0"
    for name in ("fam_force", "bam_force"):
        value = getattr(msg, name, 0.0)
        if not (math.isfinite(value) and value >= 0.0):
            return f"{name} {value!r} not finite and >= 0"
    return ""


def run(
    node_factory: Callable[[], Node],
    name: str,
    args: list[str] | None = None,
    *,
    spin: Callable[[Any, Any], None] | None = None,
    close: Callable[[Any], None] | None = None,
) -> int:
    """Spin one node alone; a bad parameter is logged and gives exit code 2.

    ``spin(executor, node)`` replaces ``executor.spin()`` (e.g. until the node is done);
    ``close(node)`` runs before the node is destroyed. ``-h``/``--help`` (before ``--ros-args``)
    prints the node's description and parameters and exits 0 (:func:`print_node_help`).
    """
    if help_requested(sys.argv[1:] if args is None else args):
        return print_node_help(node_factory, name, close)
    rclpy.init(args=args)
    try:
        try:
            node = node_factory()
        except (ParameterError, ValueError, ParameterException) as exc:
            rclpy.logging.get_logger(name).error(f"bad parameter: {exc}")
            print(f"[{name}] bad parameter: {exc}", file=sys.stderr, flush=True)
            return 2
        executor = make_executor()
        executor.add_node(node)
        freeze_startup_objects()
        try:
            if spin is None:
                executor.spin()
            else:
                spin(executor, node)
        except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
            pass
        finally:
            executor.shutdown()
            if close is not None:
                close(node)
            node.destroy_node()
        return 0
    finally:
        rclpy.try_shutdown()


def help_requested(args: list[str]) -> bool:
    """``-h`` or ``--help`` among the arguments before ``--ros-args`` (ros2 run passes them on)."""
    own = args[: args.index("--ros-args")] if "--ros-args" in args else args
    return "-h" in own or "--help" in own


def parameter_help(node: Node) -> list[str]:
    """One block per parameter of ``node``: name, type, default, range, read-only, description."""
    from rcl_interfaces.msg import ParameterType

    kinds = {
        v: k.removeprefix("PARAMETER_").lower()
        for k, v in vars(ParameterType).items()
        if k.startswith("PARAMETER_")
    }
    lines: list[str] = []
    for name in sorted(node._parameters):
        value = node.get_parameter(name).value
        d = node.describe_parameter(name)
        extra = [kinds.get(d.type, "?"), f"default {value!r}"]
        if d.additional_constraints:
            extra.append(d.additional_constraints)
        extra.append("read-only (set at start: -p name:=value)" if d.read_only else "live (ros2 param set)")
        lines.append(f"  {name}: {', '.join(extra)}")
        if d.description:
            lines.append(f"      {d.description}")
    return lines


def print_node_help(
    node_factory: Callable[[], Node], name: str, close: Callable[[Any], None] | None = None
) -> int:
    """Print the node's description and parameters and return 0, without spinning it.

    The parameters are what the node declares, so the node object is built (quietly: log level
    fatal) and destroyed at once; nothing is spun, it takes no part in a mission.
    """
    import inspect

    rclpy.init(args=["--ros-args", "--log-level", "fatal"])
    try:
        node = node_factory()
        module = sys.modules.get(type(node).__module__)
        doc = inspect.cleandoc(module.__doc__ or "") if module is not None else ""
        print(f"usage: ros2 run <package> {name} [--ros-args -p NAME:=VALUE ...]\n")
        if doc:
            print(doc + "\n")
        print("parameters (defaults from the parameter files):")
        print("\n".join(parameter_help(node)))
        if close is not None:
            close(node)
        node.destroy_node()
    except (ParameterError, ValueError, ParameterException) as exc:
        print(f"[{name}] bad parameter: {exc}", file=sys.stderr)
        return 2
    finally:
        rclpy.try_shutdown()
    return 0


def freeze_startup_objects() -> None:
    """Move every object alive after start-up out of the garbage collector's reach.

    Modules, the node and its messages live for the whole run; without this every full collection
    walks them again (about 20 ms with numba and PyBullet loaded, every few hundred ticks).
    """
    import gc

    gc.collect()
    gc.freeze()


def make_executor() -> Any:
    """The project's :class:`~bore_common.wait_set_executor.WaitSetExecutor`;
    ``BORE_EXECUTOR=single`` selects rclpy's SingleThreadedExecutor (for comparison)."""
    import os

    if os.environ.get("BORE_EXECUTOR", "waitset") == "single":
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()
    from bore_common.wait_set_executor import WaitSetExecutor

    return WaitSetExecutor()


def node_name_for(args: list[str] | None, suffix: str, default: str, valid: tuple[str, ...]) -> str:
    """``<module>_<suffix>`` if the command line sets ``-p module:=<module>`` (a valid one), else ``default``.

    Two controllers of the same kind (FAM and BAM) then get distinct node names without a remap.
    """
    for token in args if args is not None else sys.argv:
        if token.startswith("module:="):
            module = token.split(":=", 1)[1].strip().strip("'\"")
            if module in valid:
                return f"{module}_{suffix}"
    return default
