"""Writes two.serialized (Mitsuba .serialized version 4, two meshes),
mesh1.obj (the same mesh as its shape_index 1) and two_v3.serialized (the
same two meshes in version 3, single precision, in the other order), for
tests/scene_plugins.rs.

Mesh 0: a tetrahedron, positions only, single precision.
Mesh 1: a unit quad in z = 0 split into two triangles, with normals and
texture coordinates, double precision.

Run from this directory: python3 make_serialized.py
"""
import struct
import zlib

def mesh_stream(name, pos, tris, normals=None, uvs=None, double=False, version=4):
    flags = (0x1 if normals else 0) | (0x2 if uvs else 0) | (0x2000 if double else 0x1000)
    real = "d" if double else "f"
    body = struct.pack("<I", flags) + (name.encode() + b"\0" if version == 4 else b"")
    body += struct.pack("<QQ", len(pos), len(tris))
    for arr in [pos, normals, uvs]:
        if arr:
            for v in arr:
                body += struct.pack("<%d%s" % (len(v), real), *v)
    for t in tris:
        body += struct.pack("<3I", *t)
    return struct.pack("<HH", 0x041C, version) + zlib.compress(body)

tet_pos = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
tet_tris = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
tet = mesh_stream("tet", tet_pos, tet_tris)
quad_pos = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)]
quad_uv = [(0, 0), (1, 0), (1, 1), (0, 1)]
quad_n = [(0, 0, 1)] * 4
quad = mesh_stream("quad", quad_pos, [(0, 1, 2), (0, 2, 3)], quad_n, quad_uv, double=True)
with open("two.serialized", "wb") as f:
    f.write(tet + quad + struct.pack("<QQI", 0, len(tet), 2))
quad3 = mesh_stream("", quad_pos, [(0, 1, 2), (0, 2, 3)], quad_n, quad_uv, version=3)
tet3 = mesh_stream("", tet_pos, tet_tris, version=3)
with open("two_v3.serialized", "wb") as f:
    f.write(quad3 + tet3 + struct.pack("<III", 0, len(quad3), 2))
# The OBJ of mesh 1. Mitsuba flips OBJ texture v (flip_tex_coords, default
# true) and not .serialized ones, so the OBJ stores 1 - v.
with open("mesh1.obj", "w") as f:
    for p in quad_pos:
        f.write("v %g %g %g\n" % p)
    for u, v in quad_uv:
        f.write("vt %g %g\n" % (u, 1 - v))
    for n in quad_n:
        f.write("vn %g %g %g\n" % n)
    for t in [(0, 1, 2), (0, 2, 3)]:
        f.write("f " + " ".join("%d/%d/%d" % (i + 1, i + 1, i + 1) for i in t) + "\n")
print("wrote two.serialized, two_v3.serialized, mesh1.obj")
