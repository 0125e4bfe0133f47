"""Well-known binary (WKB): the geometry encoding of GeoPackage and of pyogrio.

Only what the package reads and writes: 2-D points and line strings, and the
parts of a (Multi)LineString with any of the Z, M and SRID extensions.
"""

from __future__ import annotations

import struct

import numpy as np

__all__ = ["wkb_point", "wkb_linestring", "wkb_lines"]


def wkb_point(east, north):
    """Little-endian WKB of a 2-D point."""
    return struct.pack("<BIdd", 1, 1, float(east), float(north))


def wkb_linestring(east, north):
    """Little-endian WKB of a 2-D line string."""
    xy = np.column_stack([np.asarray(east, "<f8"), np.asarray(north, "<f8")])
    return struct.pack("<BII", 1, 2, len(xy)) + xy.tobytes()


def wkb_lines(blob):
    """The parts of a WKB (Multi)LineString as a list of (east, north) arrays, else None.

    Accepts ISO and extended (PostGIS) type codes with Z and M, keeping x and y.
    """

    def header(offset):
        order = "<" if blob[offset] == 1 else ">"
        (code,) = struct.unpack_from(order + "I", blob, offset + 1)
        offset += 5
        flags = code & 0xF0000000
        if code & 0x20000000:  # EWKB SRID
            offset += 4
        base = code & 0x0FFFFFFF
        dims = 2 + bool(flags & 0x80000000) + bool(flags & 0x40000000)
        iso, base = divmod(base, 1000)
        dims += {0: 0, 1: 1, 2: 1, 3: 2}.get(iso, 0)
        return order, base, dims, offset

    def line(offset):
        order, base, dims, offset = header(offset)
        if base != 2:
            return None, offset
        (n,) = struct.unpack_from(order + "I", blob, offset)
        offset += 4
        xyz = np.frombuffer(blob, dtype=order + "f8", count=n * dims, offset=offset).reshape(n, dims)
        return (xyz[:, 0].astype(float), xyz[:, 1].astype(float)), offset + 8 * n * dims

    order, base, _, offset = header(0)
    if base == 2:
        part, _ = line(0)
        return [part]
    if base == 5:
        (count,) = struct.unpack_from(order + "I", blob, offset)
        offset += 4
        parts = []
        for _ in range(count):
            part, offset = line(offset)
            if part is None:
                return None
            parts.append(part)
        return parts
    return None
