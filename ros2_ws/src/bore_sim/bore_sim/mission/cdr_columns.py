"""Columnar reading of one topic's CDR messages: every message's field at once, by numpy.

A topic's messages nearly always share one byte layout: the same strings (frame_id, module, joint
names) and the same sequence lengths, so each field sits at the same offset in every message. The
layout is worked out from one message with the CDR rules (little-endian, each primitive aligned to
its size from the start of the payload), and the messages of that length whose layout-defining bytes
(encapsulation header, string and sequence lengths, string contents) equal the sample's are read as
one 2-D byte array. The others (a status naming a lost module, say) are deserialized one by one by
rosbags, so the result is the same as rosbags' for every message.

No rclpy: the message definitions come from a rosbags typestore.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import Any

import numpy as np
from rosbags.typesys.store import Typestore

# CDR primitives: numpy dtype and size (= alignment).
_PRIMITIVES: dict[str, tuple[str, int]] = {
    "bool": ("?", 1),
    "byte": ("u1", 1),
    "char": ("u1", 1),
    "int8": ("i1", 1),
    "uint8": ("u1", 1),
    "int16": ("<i2", 2),
    "uint16": ("<u2", 2),
    "int32": ("<i4", 4),
    "uint32": ("<u4", 4),
    "int64": ("<i8", 8),
    "uint64": ("<u8", 8),
    "float32": ("<f4", 4),
    "float64": ("<f8", 8),
}
_HEADER = 4  # encapsulation header; alignment counts from the byte after it
_BASE, _NAME, _ARRAY, _SEQUENCE = 1, 2, 3, 4  # rosbags Nodetype values


class UnsupportedLayout(ValueError):
    """The message type has a field this reader does not lay out (it falls back to rosbags)."""


class _Layout:
    """Offsets of one message's fields, and the byte ranges that fix them."""

    def __init__(self) -> None:
        # name -> (offset, dtype, count); count None: a scalar
        self.fields: dict[str, tuple[int, str, int | None]] = {}
        self.fixed: list[tuple[int, int]] = [(0, _HEADER)]  # byte ranges that must equal the sample's


def _align(pos: int, size: int) -> int:
    rel = pos - _HEADER
    return pos + (-rel % size)


def _walk(store: Typestore, msgtype: str, buf: bytes, pos: int, prefix: str, out: _Layout) -> int:
    for name, (kind, detail) in store.fielddefs[msgtype][1]:
        key = prefix + name
        if kind == _NAME:
            pos = _walk(store, detail, buf, pos, key + ".", out)
        elif kind == _BASE:
            pos = _base(detail[0], buf, pos, key, None, out)
        elif kind in (_ARRAY, _SEQUENCE):
            (elem_kind, elem), count = detail
            if kind == _SEQUENCE:
                pos = _align(pos, 4)
                (count,) = struct.unpack_from("<I", buf, pos)
                out.fixed.append((pos, pos + 4))
                pos += 4
            if elem_kind != _BASE:
                raise UnsupportedLayout(f"{msgtype}.{name}: array of messages")
            if elem[0] == "string":
                for i in range(count):
                    pos = _base("string", buf, pos, f"{key}[{i}]", None, out)
            else:
                pos = _base(elem[0], buf, pos, key, count, out)
        else:
            raise UnsupportedLayout(f"{msgtype}.{name}: field kind {kind}")
    return pos


def _base(type_name: str, buf: bytes, pos: int, key: str, count: int | None, out: _Layout) -> int:
    if type_name == "string":
        pos = _align(pos, 4)
        (n,) = struct.unpack_from("<I", buf, pos)
        out.fixed.append((pos, pos + 4 + n))  # length and contents (with the NUL)
        return pos + 4 + n
    if type_name not in _PRIMITIVES:
        raise UnsupportedLayout(f"{key}: type {type_name}")
    dtype, size = _PRIMITIVES[type_name]
    if count == 0:
        out.fields[key] = (pos, dtype, 0)  # an empty sequence: nothing aligned, nothing read
        return pos
    pos = _align(pos, size)
    out.fields[key] = (pos, dtype, count)
    return pos + size * (1 if count is None else count)


def layout(store: Typestore, msgtype: str, sample: bytes) -> _Layout:
    """The field offsets of ``sample`` (a CDR message of ``msgtype``)."""
    if sample[1] != 1:
        raise UnsupportedLayout(f"{msgtype}: not little-endian CDR")
    out = _Layout()
    _walk(store, msgtype, sample, _HEADER, "", out)
    return out


def _attribute(msg: Any, key: str) -> Any:
    for part in key.split("."):
        msg = getattr(msg, part)
    return msg


def decode_columns(
    store: Typestore, msgtype: str, raws: Sequence[bytes], fields: Sequence[str]
) -> dict[str, np.ndarray]:
    """``fields`` (dotted names of primitive fields or primitive arrays) of every message in
    ``raws``, in order: shape (n,) for a single value, (n, k) for an array of k. Equal to what
    rosbags' ``deserialize_cdr`` gives, message by message. Raises :class:`UnsupportedLayout`
    where a field's arrays differ in length between messages (no column holds them)."""
    n = len(raws)
    out: dict[str, np.ndarray] = {}
    if n == 0:
        return {f: np.zeros(0) for f in fields}
    sample = raws[0]
    try:
        lay = layout(store, msgtype, sample)
        spec = {f: lay.fields[f] for f in fields}
    except (UnsupportedLayout, KeyError):
        lay, spec = None, {}
    fast = np.zeros(n, dtype=bool)
    if lay is not None:
        size = len(sample)
        same = np.fromiter((len(r) == size for r in raws), dtype=bool, count=n)
        index = np.flatnonzero(same)
        block = np.frombuffer(b"".join(raws[i] for i in index), dtype=np.uint8).reshape(-1, size)
        ok = np.ones(index.size, dtype=bool)
        ref = np.frombuffer(sample, dtype=np.uint8)
        for a, b in lay.fixed:
            ok &= (block[:, a:b] == ref[a:b]).all(axis=1)
        fast[index[ok]] = True
        block = block[ok]
        for f, (off, dtype, count) in spec.items():
            width = np.dtype(dtype).itemsize * (1 if count is None else count)
            if width:
                values = np.ascontiguousarray(block[:, off : off + width]).view(dtype)
            else:
                values = np.empty((len(block), 0), dtype=dtype)
            col = np.empty(n if count is None else (n, count), dtype=values.dtype)
            col[fast] = values[:, 0] if count is None else values
            out[f] = col
    slow = np.flatnonzero(~fast)
    if slow.size:
        decoded = [store.deserialize_cdr(raws[i], msgtype) for i in slow]
        for f in fields:
            vals = [np.asarray(_attribute(m, f)) for m in decoded]
            shape = out[f].shape[1:] if f in out else vals[0].shape
            if any(v.shape != shape for v in vals):
                raise UnsupportedLayout(f"{msgtype}.{f}: arrays of different lengths")
            if f not in out:
                out[f] = np.empty((n, *shape), dtype=vals[0].dtype)
            out[f][slow] = vals
    return out
