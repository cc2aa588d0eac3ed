"""A minimal PNG writer (8-bit RGB, zlib from the standard library; PNG spec, ISO/IEC 15948),
for the scripts that must draw without matplotlib: the map snapshot and the rviz screenshot."""
import os
import struct
import zlib


def _chunk(tag, data):
    return (struct.pack(">I", len(data)) + tag + data +
            struct.pack(">I", zlib.crc32(tag + data) & 0xFFFFFFFF))


def write_png(path, width, height, rgb):
    """rgb: width * height * 3 bytes, rows top to bottom. Written to a temporary file first,
    then renamed, so a reader never sees half a picture."""
    stride = 3 * width
    if len(rgb) != stride * height:
        raise ValueError("write_png: %d bytes for %d x %d RGB (%d expected)"
                         % (len(rgb), width, height, stride * height))
    raw = b"".join(b"\x00" + bytes(rgb[y * stride:(y + 1) * stride]) for y in range(height))
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(b"\x89PNG\r\n\x1a\n")
        f.write(_chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)))
        f.write(_chunk(b"IDAT", zlib.compress(raw, 6)))
        f.write(_chunk(b"IEND", b""))
    os.replace(tmp, path)
