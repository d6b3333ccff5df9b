"""Live parameters of the control nodes: a set gain is in force at the next tick.

:class:`LiveGains` binds node parameters to gains.yaml entries (``kp`` -> ``anchor.kp``). A set
goes through the node's on-set-parameters callback, which validates the new values with the rule
of the file (:func:`bore_control.config.with_overrides`: the range of each entry and the cross
checks between entries; the gait also :func:`bore_control.config.check_mission`) and builds the
node's core with them; a refusal answers with the reason and changes nothing. Accepted values are
handed to the running core by :func:`bore_control.retune.retune` (the state of the core is kept:
integrals, filters, the gait's state) between two ticks: the executor runs the callback and the
ticks on one thread, so the next tick is the first with the new values.

Every other parameter of the node is made read-only (``ros2 param set`` then answers "Trying to
set a read-only parameter"): it is used at start-up only (rates, waits, topics, faults).

Imports rclpy: for the nodes, never for the pure cores.
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from bore_control.config import SWITCHES, ParameterError, with_overrides
from bore_control.retune import retune

#: Parameters rclpy declares itself; left as rclpy has them.
_RCLPY_PARAMETERS = ("use_sim_time", "start_type_description_service")


class LiveGains:
    """gains.yaml entries as live node parameters (see the module docstring).

    ``build(gains)`` makes the node's core from a Gains (raising ParameterError or ValueError on a
    combination it cannot run with); ``core()`` returns the running one. ``on_applied(gains,
    changed)``, optional, runs after a change is in the core (e.g. for what the node keeps itself).
    Bind the parameters, then call :meth:`install` once every parameter is declared.
    """

    def __init__(
        self,
        node: Node,
        gains: Any,
        build: Callable[[Any], Any],
        core: Callable[[], Any],
        on_applied: Callable[[Any, list[str]], None] | None = None,
    ) -> None:
        self.node = node
        self.gains = gains
        self._build = build
        self._core = core
        self._on_applied = on_applied
        self.bindings: dict[str, str] = {}  # parameter name -> gains key (section__field)
        self.changes: list[dict[str, Any]] = []  # every accepted change, in order
        self._pending: tuple[Any, Any, Any, list[Parameter]] | None = None

    def bind(self, parameter: str, key: str) -> None:
        """Make ``parameter`` live: it sets the gains entry ``key`` (``section__field``)."""
        self.bindings[parameter] = key

    def bind_section(self, section: str, prefix: str = "", read_only: tuple[str, ...] = ()) -> None:
        """Bind every field of gains section ``section`` (declared by ``declare_section`` with
        ``prefix``), except ``read_only`` and the profile's switches (``config.SWITCHES``: they choose
        the control law's structure, fixed at start): a new gains.yaml entry is live without further
        code."""
        for f in dataclasses.fields(getattr(self.gains, section)):
            if f.name not in read_only and f"{section}.{f.name}" not in SWITCHES:
                self.bind(prefix + f.name, f"{section}__{f.name}")

    def install(self) -> None:
        """Mark every declared parameter not bound read-only and register the set callbacks."""
        node = self.node
        for name in list(node._parameters):
            if name in self.bindings or name in _RCLPY_PARAMETERS:
                continue
            # rclpy's set_descriptor() would set the value again (a "changed" parameter event at
            # start-up); the descriptor table is what rclpy checks a set against.
            descriptor = copy.copy(node.describe_parameter(name))
            descriptor.read_only = True
            node._descriptors[name] = descriptor
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    # ------------------------------------------------------------------ callbacks

    def _validate(self, parameters: list[Parameter]) -> SetParametersResult:
        self._pending = None
        changes: dict[str, Any] = {}
        live: list[Parameter] = []
        for p in parameters:
            key = self.bindings.get(p.name)
            if key is None:
                continue  # rclpy refuses read-only ones; rclpy's own are not ours
            changes[key] = p.value
            live.append(p)
        if not changes:
            return SetParametersResult(successful=True)
        try:
            new = with_overrides(self.gains, **changes)
            fresh_old, fresh_new = self._build(self.gains), self._build(new)
        except (ParameterError, ValueError) as exc:
            reason = "; ".join(exc.problems) if isinstance(exc, ParameterError) else str(exc)
            self.node.get_logger().warn(f"refused {_describe(live)}: {reason}")
            return SetParametersResult(successful=False, reason=reason)
        self._pending = (new, fresh_old, fresh_new, live)
        return SetParametersResult(successful=True)

    def _apply(self, parameters: list[Parameter]) -> None:
        pending, self._pending = self._pending, None
        if pending is None:
            return
        new, fresh_old, fresh_new, live = pending
        changed = retune(self._core(), fresh_old, fresh_new)
        self.gains = new
        for p in live:
            self.changes.append({"parameter": p.name, "value": p.value, "key": self.bindings[p.name]})
        if self._on_applied is not None:
            self._on_applied(new, changed)
        self.node.get_logger().info(
            f"set {_describe(live)}: in force from the next tick ({', '.join(changed) or 'no change'})"
        )


def _describe(parameters: list[Parameter]) -> str:
    return ", ".join(f"{p.name} = {p.value!r}" for p in parameters)
