"""The C number conversions ArduPilot's mission storage goes through, as an x86-64 SITL build
(gcc, SSE) performs them, so that a stored value can be predicted bit for bit.

* A float assigned to an 8- or 16-bit integer field goes through a 32-bit truncating convert
  (``cvttss2si``): toward zero, a NaN or a value outside int32 becomes INT32_MIN, and the low
  bits are kept (so -20 stored in a uint16 reads back 65516, as measured on SITL).
* A float assigned to a uint32 goes through the 64-bit convert (INT64_MIN when out of range).
* Every MAVLink param is a float32; products such as ``z * 100.0f`` are float32 products.
"""
from __future__ import annotations

import math
import struct

_INT32_MIN = -(1 << 31)
_INT64_MIN = -(1 << 63)


def f32(v: float) -> float:
    """``v`` rounded to float32 (infinities and NaN kept; too large for float32 -> infinity)."""
    try:
        return struct.unpack("<f", struct.pack("<f", float(v)))[0]
    except OverflowError:
        return math.copysign(math.inf, v)


def mulf(a: float, b: float) -> float:
    """The float32 product ``a * b`` of two float32 values (C ``float * float``)."""
    return f32(f32(a) * f32(b))


def _cvt32(v: float) -> int:
    if not math.isfinite(v):
        return _INT32_MIN
    t = math.trunc(v)
    return t if _INT32_MIN <= t < -_INT32_MIN else _INT32_MIN


def _signed(v: int, bits: int) -> int:
    v &= (1 << bits) - 1
    return v - (1 << bits) if v >> (bits - 1) else v


def u8(v: float) -> int:
    """A float stored in a uint8_t."""
    return _cvt32(f32(v)) & 0xFF


def i8(v: float) -> int:
    """A float stored in an int8_t."""
    return _signed(_cvt32(f32(v)), 8)


def u16(v: float) -> int:
    """A float stored in a uint16_t."""
    return _cvt32(f32(v)) & 0xFFFF


def i16(v: float) -> int:
    """A float stored in an int16_t."""
    return _signed(_cvt32(f32(v)), 16)


def u32(v: float) -> int:
    """A float stored in a uint32_t (64-bit convert, low 32 bits)."""
    v = f32(v)
    if not math.isfinite(v) or not _INT64_MIN <= math.trunc(v) < -_INT64_MIN:
        return 0
    return math.trunc(v) & 0xFFFFFFFF


def is_negative(v: float) -> bool:
    """ArduPilot's ``is_negative``: at most minus FLT_EPSILON (2^-23)."""
    return f32(v) <= -(2.0 ** -23)


def int_u8(v: int) -> int:
    """An int32 (MISSION_ITEM_INT x / y) stored in a uint8_t."""
    return int(v) & 0xFF


def int_i16(v: int) -> int:
    """An int32 stored in an int16_t."""
    return _signed(int(v), 16)


def f16(v: float) -> float:
    """A float stored in ArduPilot's ``Float16_t`` (IEEE half precision, libcanard's rounding:
    the float32's low 12 bits cleared, rescaled, half a half-precision ulp added) and read back."""
    u = struct.unpack("<I", struct.pack("<f", f32(v)))[0]
    sign, u = u & 0x80000000, u & 0x7FFFFFFF
    if u >= 0x7F800000:
        h = 0x7FFF if u > 0x7F800000 else 0x7C00
    else:
        scaled = struct.unpack("<f", struct.pack("<I", u & 0xFFFFF000))[0] * 2.0 ** -112
        w = (struct.unpack("<I", struct.pack("<f", scaled))[0] + 0x1000) & 0xFFFFFFFF
        h = min(w, 31 << 23) >> 13
    h |= sign >> 16
    out = (h & 0x7FFF) << 13
    val = struct.unpack("<f", struct.pack("<I", out))[0] * 2.0 ** 112
    bits = struct.unpack("<I", struct.pack("<f", val))[0]
    if val >= 2.0 ** 16:  # was infinity or NaN
        bits |= 0xFF << 23
    bits |= (h & 0x8000) << 16
    return struct.unpack("<f", struct.pack("<I", bits))[0]
