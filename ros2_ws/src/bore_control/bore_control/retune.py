"""New parameters into a running core, keeping its state: the pure half of live parameters.

A core (a gait state machine, a module controller and its control law and PIDs) mixes what its
constructor derives from the parameter files with the state it builds up while running (integrals,
filters, the gait's state, learned friction). :func:`retune` tells them apart without a list of
either: it builds the core twice from scratch, once with the parameters in force and once with the
new ones, and copies into the running core only the attributes in which the two fresh cores differ.
Those are, by construction, the ones the changed parameters determine; the rest (the state, and
whatever the change does not touch) stays as it is. So an entry added to gains.yaml and read by a
constructor is live without further code.

An object that caches values derived from its parameters (a PID's discretised coefficients)
defines ``parameters_changed()``; :func:`retune` calls it after changing any of its attributes.

Pure Python: no rclpy (the nodes' parameter callbacks are in :mod:`bore_control.live_params`).
"""

from __future__ import annotations

import copy
from typing import Any

_SCALARS = (int, float, str, bool, bytes, type(None))


def _attributes(obj: Any) -> list[str]:
    names: list[str] = []
    for klass in type(obj).__mro__:
        names.extend(s for s in getattr(klass, "__slots__", ()) if s not in ("__dict__", "__weakref__"))
    names.extend(getattr(obj, "__dict__", {}))
    return [n for n in dict.fromkeys(names) if hasattr(obj, n)]


def _composite(value: Any) -> bool:
    """An object to descend into (a law, a PID), not a value to compare (numbers, lists of them,
    dataclasses and enums compare by value)."""
    if isinstance(value, _SCALARS) or callable(value) and not hasattr(value, "__dict__"):
        return False
    if type(value).__eq__ is not object.__eq__:
        return False
    return hasattr(value, "__dict__") or bool(getattr(type(value), "__slots__", ()))


def _same(a: Any, b: Any) -> bool:
    try:
        return bool(a == b)
    except (TypeError, ValueError):  # e.g. numpy arrays: compared element-wise
        try:
            import numpy as np

            return bool(np.array_equal(a, b))
        except (TypeError, ValueError):
            return a is b


def retune(running: Any, fresh_old: Any, fresh_new: Any, path: str = "") -> list[str]:
    """Copy into ``running`` what ``fresh_new`` has differently from ``fresh_old``; return the
    changed attribute paths (``law.pid.kp``, ...).

    ``fresh_old`` and ``fresh_new`` are cores just built (same class as ``running``) with the
    parameters in force and with the new ones. Objects are descended into; lists of objects element
    by element; any other attribute that differs is replaced by a copy of ``fresh_new``'s.
    """
    changed: list[str] = []
    for name in _attributes(fresh_new):
        old, new = getattr(fresh_old, name, None), getattr(fresh_new, name)
        here = f"{path}{name}"
        if _composite(new) and type(old) is type(new) and hasattr(running, name):
            changed += retune(getattr(running, name), old, new, here + ".")
            continue
        if (
            isinstance(new, list)
            and isinstance(old, list)
            and len(old) == len(new)
            and new
            and all(_composite(v) for v in new)
        ):
            target = getattr(running, name)
            for i, (o, n) in enumerate(zip(old, new, strict=True)):
                changed += retune(target[i], o, n, f"{here}[{i}].")
            continue
        if not _same(old, new):
            setattr(running, name, copy.deepcopy(new))
            changed.append(here)
    if changed and hasattr(running, "parameters_changed"):
        running.parameters_changed()
    return changed
