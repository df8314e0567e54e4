"""The wire protocol from Python, through the firmware's own C codec (core_c/src/proto.c).

Messages are described by the C descriptor table, so field names here are the C struct members and a
layout change in C needs no edit in Python. ``encode`` gives complete COBS frames with the delimiter;
``Decoder`` turns a byte stream back into ``Message`` objects and counts what it drops.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterator

from slipgrip._core import ffi, lib

__all__ = ["MESSAGES", "Message", "Decoder", "encode", "message_id", "NACK_REASONS", "PROTOCOL_VERSION"]

PROTOCOL_VERSION = int(lib.SG_PROTO_VERSION)

_TYPES = {
    lib.SG_FIELD_U8: "u8", lib.SG_FIELD_I8: "i8", lib.SG_FIELD_U16: "u16", lib.SG_FIELD_I16: "i16",
    lib.SG_FIELD_U32: "u32", lib.SG_FIELD_I32: "i32", lib.SG_FIELD_F32: "f32", lib.SG_FIELD_BYTES: "bytes",
}


@dataclass(frozen=True)
class Field:
    name: str
    kind: str     # u8 i8 u16 i16 u32 i32 f32 bytes
    count: int    # array length (byte length for bytes)


@dataclass(frozen=True)
class MessageType:
    id: int
    name: str
    payload_size: int
    fields: tuple[Field, ...]

    @property
    def c_type(self) -> str:
        return "sg_msg_empty_t" if not self.fields else f"sg_msg_{self.name}_t"


def _load() -> dict[str, MessageType]:
    out = {}
    for i in range(lib.sg_proto_desc_count()):
        d = lib.sg_proto_desc_at(i)
        fields = tuple(Field(ffi.string(d.fields[k].name).decode(), _TYPES[d.fields[k].type], d.fields[k].count)
                       for k in range(d.field_count))
        name = ffi.string(d.name).decode()
        out[name] = MessageType(int(d.id), name, int(d.payload_size), fields)
    return out


#: Every message of the protocol by name.
MESSAGES: dict[str, MessageType] = _load()
_BY_ID = {m.id: m for m in MESSAGES.values()}

#: NACK reason codes by value.
NACK_REASONS = {int(getattr(lib, n)): n[len("SG_NACK_"):].lower() for n in dir(lib) if n.startswith("SG_NACK_")}


def message_id(name: str) -> int:
    try:
        return MESSAGES[name].id
    except KeyError:
        raise ValueError(f"unknown message {name!r}; known: {', '.join(sorted(MESSAGES))}") from None


@dataclass(frozen=True)
class Message:
    """A received frame: message name, id, sequence and its fields (arrays as lists, text as str)."""

    name: str
    id: int
    seq: int
    fields: dict[str, Any]

    def __getattr__(self, item: str) -> Any:
        try:
            return self.fields[item]
        except KeyError:
            raise AttributeError(item) from None


def _to_python(kind: str, count: int, value: Any) -> Any:
    if kind == "bytes":
        return bytes(value).split(b"\0", 1)[0].decode("utf-8", "replace")
    if count > 1:
        return [float(v) if kind == "f32" else int(v) for v in value]
    return float(value) if kind == "f32" else int(value)


def encode(name: str, seq: int = 0, **fields: Any) -> bytes:
    """One complete frame (COBS, trailing 0x00) of message `name`. Missing fields are zero."""
    mt = MESSAGES.get(name)
    if mt is None:
        message_id(name)  # raises with the list of names
    known = {f.name: f for f in mt.fields}
    unknown = set(fields) - set(known)
    if unknown:
        raise ValueError(f"message {name!r} has no field(s) {sorted(unknown)}; fields: {sorted(known)}")
    msg = ffi.new(f"{mt.c_type} *")
    for key, value in fields.items():
        f = known[key]
        if f.kind == "bytes":
            raw = value.encode() if isinstance(value, str) else bytes(value)
            if len(raw) > f.count:
                raise ValueError(f"{name}.{key} holds at most {f.count} bytes, got {len(raw)}")
            getattr(msg, key)[0:len(raw)] = list(raw)
        elif f.count > 1:
            values = list(value)
            if len(values) != f.count:
                raise ValueError(f"{name}.{key} needs {f.count} values, got {len(values)}")
            getattr(msg, key)[0:f.count] = values
        else:
            try:
                setattr(msg, key, value)
            except OverflowError:
                raise ValueError(f"{name}.{key} = {value!r} does not fit a {f.kind}") from None
    buf = ffi.new(f"uint8_t[{lib.SG_PROTO_MAX_ENCODED}]")
    n = ffi.new("size_t *")
    status = lib.sg_proto_encode(mt.id, seq & 0xFFFF, msg, buf, lib.SG_PROTO_MAX_ENCODED, n)
    if status != lib.SG_OK:
        raise ValueError(f"cannot encode {name}: status {status}")
    return bytes(ffi.buffer(buf, n[0]))


class Decoder:
    """Stream decoder around the firmware's sg_proto_decoder_t."""

    def __init__(self) -> None:
        self._c = ffi.new("sg_proto_decoder_t *")
        lib.sg_proto_decoder_init(self._c)
        self._frame = ffi.new("sg_proto_frame_t *")
        self._used = ffi.new("size_t *")

    def feed(self, data: bytes) -> Iterator[Message]:
        """Yields each valid message completed by `data` (partial frames are kept for the next call)."""
        view = ffi.from_buffer(data)
        pos, total = 0, len(data)
        while pos < total:
            got = lib.sg_proto_decoder_push(self._c, view + pos, total - pos, self._used, self._frame)
            pos += self._used[0]
            if got == lib.SG_PROTO_FRAME:  # refused frames (unknown id, wrong length) are counted only
                yield self.message(self._frame)

    @staticmethod
    def name_of(frame) -> str:
        """The message name of a validated sg_proto_frame_t."""
        return _BY_ID[frame.id].name

    @staticmethod
    def message(frame) -> Message:
        """The Message of a validated sg_proto_frame_t (from this decoder or the host servo's rings)."""
        mt = _BY_ID[frame.id]
        msg = ffi.new(f"{mt.c_type} *")
        if lib.sg_proto_decode(frame, msg, ffi.sizeof(mt.c_type)) != lib.SG_OK:
            raise RuntimeError(f"decoder delivered an undecodable {mt.name} frame")  # C guarantees otherwise
        fields = {f.name: _to_python(f.kind, f.count, getattr(msg, f.name)) for f in mt.fields}
        return Message(mt.name, mt.id, int(frame.seq), fields)

    @property
    def counters(self) -> dict[str, int]:
        """Frames delivered and everything dropped, by reason."""
        c = self._c
        return {"frames": c.frames, "crc_errors": c.crc_errors, "cobs_errors": c.cobs_errors,
                "length_errors": c.length_errors, "oversize": c.oversize, "unknown_id": c.unknown_id}
