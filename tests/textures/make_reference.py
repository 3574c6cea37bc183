"""Reference values for tests/textures.rs, from Mitsuba 3 (scalar_rgb).

Writes `tex4x3.png` (a 4 x 3 sRGB image with distinct texels) and
`reference.json`: the values Mitsuba's `bitmap` (every filter_type x wrap_mode,
raw on/off, with and without to_uv) and `checkerboard` (with to_uv, and with
a bitmap as color1) return at fixed uv points, some outside [0, 1]^2.

Run from this directory: python3 make_reference.py   (Mitsuba 3.9.1)
"""
import json
import struct
import zlib
import mitsuba as mi

mi.set_variant("scalar_rgb")

# 8-bit sRGB texels, distinct in every channel.
w, h = 4, 3
rows = b"".join(
    b"\0" + bytes(v for i in range(w) for v in (20 + 60 * i, 30 + 90 * j, (37 * (i + w * j)) % 256))
    for j in range(h))

def chunk(tag, data):
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", zlib.crc32(tag + data))

with open("tex4x3.png", "wb") as f:
    f.write(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(rows)) + chunk(b"IEND", b""))

uvs = [(0.1, 0.1), (0.37, 0.52), (0.6, 0.95), (0.999, 0.01), (0.0, 0.0), (1.0, 1.0),
       (-0.3, 0.4), (1.2, -0.7), (2.61, 1.33), (-1.05, -2.2), (0.125, 0.5)]
transforms = {
    "identity": mi.ScalarTransform4f(),
    "translate": mi.ScalarTransform4f().translate([0.25, -0.1, 0]),
    "scale_rotate": mi.ScalarTransform4f().rotate([0, 0, 1], 30).scale([2, 3, 1]),
}

def sample(tex):
    si = mi.SurfaceInteraction3f()
    out = []
    for uv in uvs:
        si.uv = mi.Point2f(*uv)
        c = tex.eval(si)
        out.append([float(c[0]), float(c[1]), float(c[2])])
    return out

cases = []
for filt in ["bilinear", "nearest"]:
    for wrap in ["repeat", "mirror", "clamp"]:
        for raw in [False, True]:
            for tname, T in transforms.items():
                tex = mi.load_dict({"type": "bitmap", "filename": "tex4x3.png",
                                    "filter_type": filt, "wrap_mode": wrap,
                                    "raw": raw, "to_uv": T})
                cases.append({"kind": "bitmap", "filter_type": filt, "wrap_mode": wrap,
                              "raw": raw, "to_uv": tname, "values": sample(tex)})
for tname, T in transforms.items():
    tex = mi.load_dict({"type": "checkerboard", "to_uv": T,
                        "color0": {"type": "rgb", "value": [0.9, 0.5, 0.1]},
                        "color1": {"type": "rgb", "value": [0.05, 0.2, 0.7]}})
    cases.append({"kind": "checkerboard", "to_uv": tname, "values": sample(tex)})
tex = mi.load_dict({"type": "checkerboard",
                    "color1": {"type": "bitmap", "filename": "tex4x3.png", "filter_type": "nearest"}})
cases.append({"kind": "checkerboard_bitmap", "to_uv": "identity", "values": sample(tex)})
tex = mi.load_dict({"type": "checkerboard"})
cases.append({"kind": "checkerboard_default", "to_uv": "identity", "values": sample(tex),
              "mean": float(tex.mean())})

json.dump({"uvs": uvs,
           "transforms": {k: [[float(v.matrix[r][c]) for c in range(4)] for r in range(4)]
                          for k, v in transforms.items()},
           "cases": cases}, open("reference.json", "w"), indent=1)
print(len(cases), "cases")
