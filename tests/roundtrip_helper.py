"""Helper process of tests/test_msgs_roundtrip.py: ``python roundtrip_helper.py pub|sub``.

``pub`` publishes one deterministic, non-default instance of every bore_msgs message (latched) and spins;
``sub`` receives them, compares each field with the instance it builds itself, prints one JSON line per
type (``{"type": ..., "ok": ..., "diff": ...}``) and exits when all arrived (or after its deadline).
"""

from __future__ import annotations

import json
import sys
import time
from typing import Any

import bore_msgs.msg as bm
import rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

TYPES = [
    "Activation",
    "AnchorState",
    "PropulsionState",
    "DrillState",
    "VelocityCommand",
    "ModulePositions",
    "GaitStatus",
    "SimStatus",
]
QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
INT_BITS = {
    "int8": 7,
    "uint8": 8,
    "int16": 15,
    "uint16": 16,
    "int32": 31,
    "uint32": 32,
    "int64": 63,
    "uint64": 64,
}


def _scalar(kind: str, seed: int) -> Any:
    if kind in ("double", "float"):
        return seed * 0.25 + 0.125  # exactly representable in float32 too
    if kind == "boolean":
        return seed % 2 == 1
    if kind == "string":
        return f"s{seed}-\u00e9"
    if kind in INT_BITS:
        bits = INT_BITS[kind]
        return (
            (seed * 37) % (2**bits - 1)
            if kind.startswith("u")
            else (seed * 37) % (2**bits - 1) - 2 ** (bits - 1)
        )
    if kind in ("octet", "char", "byte"):
        return seed % 200
    raise ValueError(kind)


def fill(msg: Any, seed: int = 1) -> Any:
    """Give every field of ``msg`` a value derived from ``seed`` and its position (no defaults left)."""
    for i, (name, kind) in enumerate(msg.get_fields_and_field_types().items()):
        s = seed * 10 + i + 1
        current = getattr(msg, name)
        if "/" in kind and "<" not in kind and "[" not in kind:
            fill(current, s)
            continue
        if kind.startswith("sequence<"):
            inner = kind[len("sequence<") : -1].split(",")[0]
            setattr(msg, name, [_scalar(inner, s + k) for k in range(3)])
        elif kind.endswith("]"):
            inner, n = kind[:-1].split("[")
            setattr(msg, name, [_scalar(inner, s + k) for k in range(int(n))])
        elif kind == "builtin_interfaces/Time":
            fill(current, s)
        else:
            setattr(msg, name, _scalar(kind, s))
    return msg


def plain(value: Any) -> Any:
    if hasattr(value, "get_fields_and_field_types"):
        return {n: plain(getattr(value, n)) for n in value.get_fields_and_field_types()}
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value


def expected(type_name: str) -> Any:
    return fill(getattr(bm, type_name)(), seed=TYPES.index(type_name) + 1)


def main() -> int:
    role = sys.argv[1]
    rclpy.init()
    node = rclpy.create_node(f"roundtrip_{role}")
    try:
        if role == "pub":
            pubs = []
            for t in TYPES:
                pub = node.create_publisher(getattr(bm, t), f"/roundtrip/{t}", QOS)
                pub.publish(expected(t))
                pubs.append(pub)
            print("published", flush=True)
            rclpy.spin(node)
            return 0
        got: dict[str, Any] = {}
        for t in TYPES:
            node.create_subscription(
                getattr(bm, t), f"/roundtrip/{t}", lambda m, t=t: got.setdefault(t, m), QOS
            )
        deadline = time.monotonic() + float(sys.argv[2] if len(sys.argv) > 2 else 60)
        while len(got) < len(TYPES) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
        for t in TYPES:
            want = plain(expected(t))
            have = plain(got[t]) if t in got else None
            diff = None if have == want else {"want": want, "have": have}
            print(json.dumps({"type": t, "ok": have == want, "diff": diff}), flush=True)
        return 0 if len(got) == len(TYPES) else 2
    except KeyboardInterrupt:
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
