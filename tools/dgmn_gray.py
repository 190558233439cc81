#!/usr/bin/env python3
"""Read an image as gray values exactly as `dgmn` does (crates/dgmn-io), for Python tools.

Rules (the same as `dgmn_io::read_gray`):
  * PNG and TIFF integer samples are divided by 2^bits - 1 (255 or 65535; 32-bit unsigned gray
    TIFFs by 2^32 - 1);
  * colour is converted with the Rec. 709 / sRGB luma weights on the stored values,
    Y = 0.2126 R + 0.7152 G + 0.0722 B, and clamped to [0, 1]; alpha is ignored;
  * float TIFFs and .npy arrays (float32/float64) are taken as they are.

PNGs are decoded here with zlib (PIL reduces 16-bit colour PNGs to 8 bits, and its
`convert('L')` uses Rec. 601 weights and 8 bits, which is not what dgmn reads). TIFFs go through
tifffile when it is installed, else PIL (8/16-bit gray and 8-bit colour).

    python tools/dgmn_gray.py IMAGE            # prints shape, min, mean, max
    python tools/dgmn_gray.py IMAGE --npy OUT  # writes the float32 array
"""

import struct
import sys
import zlib

import numpy as np

LUMA = np.array([0.2126, 0.7152, 0.0722])


def _luma(rgb):
    return rgb[..., 0] * LUMA[0] + rgb[..., 1] * LUMA[1] + rgb[..., 2] * LUMA[2]


def _to_gray(arr, max_value):
    """`arr` H×W or H×W×C (C = 2 gray+alpha, 3 RGB, 4 RGBA) to float32 gray in dgmn's way."""
    a = arr.astype(np.float64)
    if a.ndim == 2:
        g = a / max_value
    elif a.shape[2] in (1, 2):
        g = a[..., 0] / max_value
    else:
        g = _luma(a[..., :3]) / max_value
        if max_value > 1.0:
            g = np.clip(g, 0.0, 1.0)
    return g.astype(np.float32)


def _unfilter(raw, h, w, bpp, row_bytes):
    out = np.zeros((h, row_bytes), dtype=np.uint8)
    prev = np.zeros(row_bytes, dtype=np.int32)
    pos = 0
    for y in range(h):
        f = raw[pos]
        line = np.frombuffer(raw, dtype=np.uint8, count=row_bytes, offset=pos + 1).astype(np.int32)
        pos += 1 + row_bytes
        cur = np.zeros(row_bytes, dtype=np.int32)
        if f == 0:
            cur = line
        elif f == 2:
            cur = (line + prev) & 0xFF
        elif f == 1:
            cur = (np.cumsum(line.reshape(-1, bpp), axis=0) & 0xFF).reshape(-1)
        else:
            for x in range(row_bytes):
                a = cur[x - bpp] if x >= bpp else 0
                b = prev[x]
                c = prev[x - bpp] if x >= bpp else 0
                if f == 1:
                    p = a
                elif f == 3:
                    p = (a + b) >> 1
                elif f == 4:
                    pa, pb, pc = abs(b - c), abs(a - c), abs(a + b - 2 * c)
                    p = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                else:
                    raise ValueError(f"bad PNG filter type {f}")
                cur[x] = (line[x] + p) & 0xFF
        out[y] = cur
        prev = cur
    return out


def _read_png(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path}: not a PNG file")
    pos, idat, ihdr = 8, [], None
    while pos < len(data):
        (n,) = struct.unpack(">I", data[pos : pos + 4])
        kind = data[pos + 4 : pos + 8]
        body = data[pos + 8 : pos + 8 + n]
        (crc,) = struct.unpack(">I", data[pos + 8 + n : pos + 12 + n])
        if zlib.crc32(kind + body) & 0xFFFFFFFF != crc:
            raise ValueError(f"{path}: chunk {kind!r} at byte {pos}: CRC mismatch")
        if kind == b"IHDR":
            ihdr = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
        pos += 12 + n
    w, h, depth, ctype, _, _, interlace = ihdr
    if interlace or ctype == 3 or depth < 8:
        from PIL import Image  # palette, interlaced or sub-byte images: rare, let PIL expand them

        return _to_gray(np.asarray(Image.open(path).convert("RGB")), 255.0)
    channels = {0: 1, 2: 3, 4: 2, 6: 4}[ctype]
    bpp = channels * depth // 8
    rows = _unfilter(zlib.decompress(b"".join(idat)), h, w, bpp, w * bpp)
    if depth == 16:
        px = rows.reshape(h, w * channels, 2)
        px = (px[..., 0].astype(np.uint16) << 8) | px[..., 1]
        max_value = 65535.0
    else:
        px = rows
        max_value = 255.0
    px = px.reshape(h, w, channels) if channels > 1 else px.reshape(h, w)
    return _to_gray(px, max_value)


def _read_tiff(path):
    try:
        import tifffile

        a = tifffile.imread(path)
    except ImportError:
        from PIL import Image

        a = np.asarray(Image.open(path))
    if a.dtype.kind == "f":
        g = a if a.ndim == 2 else _luma(a[..., :3].astype(np.float64))
        return np.asarray(g, dtype=np.float32)
    if a.dtype.kind != "u" or a.dtype.itemsize not in (1, 2, 4):
        raise ValueError(f"{path}: TIFF samples of type {a.dtype} are not read by dgmn")
    return _to_gray(a, float(2 ** (8 * a.dtype.itemsize) - 1))


def read_gray(path):
    """The image at `path` as a float32 H×W array, as `dgmn` reads it."""
    p = str(path).lower()
    if p.endswith(".png"):
        g = _read_png(path)
    elif p.endswith((".tif", ".tiff")):
        g = _read_tiff(path)
    elif p.endswith(".npy"):
        g = np.load(path)
        if g.ndim != 2 or g.dtype.kind != "f":
            raise ValueError(f"{path}: dgmn reads 2-D float32/float64 arrays only")
        g = g.astype(np.float32)
    else:
        raise ValueError(f"{path}: unsupported extension (png, tif, tiff, npy)")
    if not np.isfinite(g).all():
        raise ValueError(f"{path}: non-finite values")
    return g


if __name__ == "__main__":
    g = read_gray(sys.argv[1])
    if len(sys.argv) == 4 and sys.argv[2] == "--npy":
        np.save(sys.argv[3], g)
    print(f"{g.shape} min {g.min():.6f} mean {g.mean():.6f} max {g.max():.6f}")
