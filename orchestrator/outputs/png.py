"""PNG files written from a figure's RGBA pixels with zlib's fastest level and no row filter.

Pillow's PNG writer, which matplotlib uses, spends most of its time choosing row filters, which buys
little on plots (white space and thin lines): about 15 ms of each 880 x 770 figure, against 6 ms here for
a file of the same size. The pixels are the ones given, unchanged (tests/orchestrator/test_png.py reads
them back and compares them with matplotlib's own PNG of the same figure)."""
from __future__ import annotations

import struct
import zlib
from pathlib import Path

import numpy as np

SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _chunk(kind: bytes, body: bytes) -> bytes:
    return struct.pack(">I", len(body)) + kind + body + struct.pack(">I", zlib.crc32(kind + body))


def png_bytes(rgba, width: int, height: int, dpi: float, software: str = "") -> bytes:
    """A PNG (8-bit RGBA) of ``rgba`` (``height`` rows of ``width`` pixels, 4 bytes each, top row first),
    which says ``dpi`` (as matplotlib's files do) and, when given, the software that made it."""
    rows = np.frombuffer(rgba, np.uint8)
    if rows.size != width * height * 4:
        raise ValueError(f"{rows.size} bytes are not {width} x {height} RGBA pixels")
    raw = np.empty((height, width * 4 + 1), np.uint8)
    raw[:, 0] = 0                       # each row: filter type 0 (none), then its bytes
    raw[:, 1:] = rows.reshape(height, width * 4)
    per_metre = int(dpi / 0.0254 + 0.5)
    return b"".join([SIGNATURE, _chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)),
                     _chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1)),
                     _chunk(b"tEXt", b"Software\0" + software.encode("latin-1")) if software else b"",
                     _chunk(b"IDAT", zlib.compress(raw, 1)), _chunk(b"IEND", b"")])


def write_png(path, rgba, width: int, height: int, dpi: float, software: str = "") -> Path:
    """Write :func:`png_bytes` to ``path``; returns it."""
    path = Path(path)
    path.write_bytes(png_bytes(rgba, width, height, dpi, software))
    return path
