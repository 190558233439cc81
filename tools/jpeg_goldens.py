"""Goldens for `dgmn_degrade::texture::jpeg_code`: images coded by libjpeg through Pillow.

Writes `fixtures/degrade/jpeg_goldens.json`: for several luminance tables (IJG quality 50, 75
and 90, and the quality-75 table the InkJetDroplet frames carry), small 8-bit gray images
(a flat field with noise, a tilted field with noise, a dark droplet on a bright background with
noise; sizes that are not multiples of 8, so the padding of edge blocks is exercised), the
bytes after a JPEG round trip by libjpeg (Pillow, grayscale, baseline, the table given as
`qtables`). The Rust stage is an exact-arithmetic DCT quantiser, libjpeg's DCT is an integer
approximation, so the test checks agreement within a level or two, not bit equality.

Run: `python tools/jpeg_goldens.py` (numpy, Pillow). Regenerating needs nothing else.
"""
import io, json, sys
import numpy as np
import PIL
from PIL import Image

def ijg(q):
    std = [16,11,10,16,24,40,51,61,12,12,14,19,26,58,60,55,14,13,16,24,40,57,69,56,14,17,22,29,51,87,80,62,
           18,22,37,56,68,109,103,77,24,35,55,64,81,104,113,92,49,64,78,87,103,121,120,101,72,92,95,98,112,100,103,99]
    s = 5000 // q if q < 50 else 200 - 2 * q
    return [min(255, max(1, (v * s + 50) // 100)) for v in std]

def images(rng):
    h, w = 45, 53
    yy, xx = np.mgrid[0:h, 0:w]
    flat = 0.57 + 0.012 * rng.standard_normal((h, w))
    tilt = 0.4 + 0.004 * xx + 0.002 * yy + 0.01 * rng.standard_normal((h, w))
    d = np.hypot(xx - 25.3, yy - 21.7)
    drop = np.where(d < 14, 0.04, 0.6) + 0.008 * rng.standard_normal((h, w))
    drop[np.hypot(xx - 26, yy - 22) < 4] = 0.98
    return {"flat": flat, "tilt": tilt, "drop": drop}

def main():
    rng = np.random.default_rng(20261220)
    tables = {"q50": ijg(50), "q75": ijg(75), "q90": ijg(90)}
    out = {"pillow": PIL.__version__, "numpy": np.__version__, "cases": []}
    imgs = {k: np.clip(np.round(v * 255), 0, 255).astype(np.uint8) for k, v in images(rng).items()}
    for tname, table in tables.items():
        for iname, img in imgs.items():
            buf = io.BytesIO()
            Image.fromarray(img, mode="L").save(buf, "JPEG", qtables=[table], subsampling=0)
            dec = np.asarray(Image.open(io.BytesIO(buf.getvalue())).convert("L"))
            # The table Pillow wrote, read back (natural order).
            back = Image.open(io.BytesIO(buf.getvalue())).quantization[0]
            assert list(back) == table, (tname, list(back)[:8], table[:8])
            out["cases"].append({
                "table_name": tname, "image": iname, "shape": list(img.shape),
                "table": table, "input": img.flatten().tolist(), "decoded": dec.flatten().tolist(),
            })
    path = "fixtures/degrade/jpeg_goldens.json"
    with open(path, "w") as f:
        json.dump(out, f)
    print(f"wrote {path}: {len(out['cases'])} cases, Pillow {PIL.__version__}, numpy {np.__version__}", file=sys.stderr)

if __name__ == "__main__":
    main()
