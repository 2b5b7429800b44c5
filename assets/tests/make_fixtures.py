#!/usr/bin/env python3
"""Writes the small mesh fixtures in this folder (see LICENSE.md). Standard library only.

Run from anywhere: python3 assets/tests/make_fixtures.py
Every shape is built here from coordinates; nothing is copied from elsewhere.
"""
import base64
import json
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))

# Unit cube [-0.5, 0.5]^3. Corner i: bit 0 = x, bit 1 = y, bit 2 = z (0 = min, 1 = max).
CUBE_V = [((i & 1) - 0.5, ((i >> 1) & 1) - 0.5, ((i >> 2) & 1) - 0.5) for i in range(8)]
# Outward counter-clockwise quads: -x, +x, -y, +y, -z, +z.
CUBE_QUADS = [(0, 4, 6, 2), (1, 3, 7, 5), (0, 1, 5, 4), (2, 6, 7, 3), (0, 2, 3, 1), (4, 5, 7, 6)]
CUBE_NORMALS = [(-1, 0, 0), (1, 0, 0), (0, -1, 0), (0, 1, 0), (0, 0, -1), (0, 0, 1)]
CUBE_TRIS = [t for (a, b, c, d) in CUBE_QUADS for t in ((a, b, c), (a, c, d))]

# Tetrahedron on the origin corner, outward: volume 1/6.
TET_V = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
TET_TRIS = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def write(name, data):
    mode = "wb" if isinstance(data, bytes) else "w"
    with open(os.path.join(HERE, name), mode, newline="" if mode == "w" else None) as f:
        f.write(data)


def obj():
    lines = ["# Two objects: a unit cube with UVs and per-face normals, and a tetrahedron",
             "# given with negative (relative) indices.", "mtllib none.mtl", "o cube"]
    lines += ["v %g %g %g" % v for v in CUBE_V]
    lines += ["vt 0 0", "vt 1 0", "vt 1 1", "vt 0 1"]
    lines += ["vn %d %d %d" % n for n in CUBE_NORMALS]
    lines += ["usemtl brick", "s off"]
    for f, quad in enumerate(CUBE_QUADS):
        if f == 3:
            lines.append("usemtl roof")
        lines.append("f " + " ".join("%d/%d/%d" % (v + 1, k + 1, f + 1) for k, v in enumerate(quad)))
    lines += ["o tetra", "g ignored_group"]
    lines += ["v %g %g %g" % (x + 3, y, z) for (x, y, z) in TET_V]
    lines += ["usemtl stone"]
    for t in TET_TRIS:
        lines.append("f " + " ".join(str(v - 4) for v in t))
    write("two_objects.obj", "\r\n".join(lines) + "\r\n")


def ply_ascii():
    head = ["ply", "format ascii 1.0", "comment tetrahedron with normals, an extra face property",
            "comment and an element the reader must skip",
            "element vertex 4", "property float x", "property float y", "property float z",
            "property float nx", "property float ny", "property float nz",
            "element face 4", "property list uchar int vertex_indices", "property uchar flags",
            "element material 2", "property list uchar uchar name", "property float shininess",
            "end_header"]
    body = []
    for v in TET_V:
        n = [c - 0.25 for c in v]
        l = sum(c * c for c in n) ** 0.5
        body.append("%g %g %g %.6f %.6f %.6f" % (v + tuple(c / l for c in n)))
    body += ["3 %d %d %d 7" % t for t in TET_TRIS]
    body += ["2 65 66 0.5", "0 1.0"]
    write("tetra_ascii.ply", "\n".join(head + body) + "\n")


def ply_binary_le():
    head = ("ply\nformat binary_little_endian 1.0\ncomment cube as quads, double positions, colours to skip\n"
            "element vertex 8\nproperty double x\nproperty double y\nproperty double z\n"
            "property uchar red\nproperty uchar green\nproperty uchar blue\n"
            "element face 6\nproperty list uchar int vertex_indices\n"
            "element edge 2\nproperty int vertex1\nproperty int vertex2\nend_header\n").encode()
    body = b"".join(struct.pack("<dddBBB", *v, 200, 100, 50) for v in CUBE_V)
    body += b"".join(struct.pack("<B4i", 4, *q) for q in CUBE_QUADS)
    body += struct.pack("<2i", 0, 1) + struct.pack("<2i", 1, 3)
    write("cube_binary_le.ply", head + body)


def ply_binary_be():
    head = ("ply\nformat binary_big_endian 1.0\ncomment tetrahedron with s,t texture coordinates\n"
            "element vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
            "property float s\nproperty float t\n"
            "element face 4\nproperty uchar flags\nproperty list uint8 uint32 vertex_index\nend_header\n").encode()
    body = b"".join(struct.pack(">5f", *v, v[0], v[1]) for v in TET_V)
    body += b"".join(struct.pack(">BB3I", 1, 3, *t) for t in TET_TRIS)
    write("tetra_binary_be.ply", head + body)


def stl():
    lines = ["solid cube"]
    for t, (a, b, c) in enumerate(CUBE_TRIS):
        lines.append("  facet normal %d %d %d" % CUBE_NORMALS[t // 2])
        lines.append("    outer loop")
        for v in (a, b, c):
            lines.append("      vertex %g %g %g" % CUBE_V[v])
        lines += ["    endloop", "  endfacet"]
    lines.append("endsolid cube")
    write("cube_ascii.stl", "\n".join(lines) + "\n")
    # The 80-byte header starts with "solid" on purpose: binary detection must not trust it.
    header = b"solid binary cube written by make_fixtures.py".ljust(80, b" ")
    recs = b"".join(struct.pack("<12fH", *CUBE_NORMALS[t // 2], *CUBE_V[a], *CUBE_V[b], *CUBE_V[c], 0)
                    for t, (a, b, c) in enumerate(CUBE_TRIS))
    write("cube_binary.stl", header + struct.pack("<I", len(CUBE_TRIS)) + recs)


def gltf_doc(buffer_uri):
    """A node hierarchy: root (translate x+10, scale 2) with a plain box child and a mirrored
    box child, plus a root-level triangle-strip quad. Returns (json text, buffer bytes)."""
    pos = b"".join(struct.pack("<3f", *v) for v in CUBE_V)
    idx = b"".join(struct.pack("<3H", *t) for t in CUBE_TRIS)
    strip = b"".join(struct.pack("<3f", *v) for v in [(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0)])
    buf = pos + idx + strip  # 96 + 72 + 48 bytes, every part 4-byte aligned
    doc = {
        "asset": {"version": "2.0", "generator": "make_fixtures.py"},
        "scene": 0,
        "scenes": [{"nodes": [0, 3]}],
        "nodes": [
            {"name": "root", "translation": [10, 0, 0], "scale": [2, 2, 2], "children": [1, 2]},
            {"name": "box", "mesh": 0, "translation": [0, 1, 0],
             "extras": {"destructible": True, "hp": 5}},
            {"name": "mirror", "mesh": 0, "translation": [0, 0, 5], "scale": [-1, 1, 1]},
            {"mesh": 1},
        ],
        "meshes": [
            {"name": "box_mesh", "primitives": [
                {"attributes": {"POSITION": 0}, "indices": 1, "material": 0},
                {"attributes": {"POSITION": 0}, "indices": 2, "material": 1}]},
            {"name": "strip_mesh", "primitives": [{"attributes": {"POSITION": 3}, "mode": 5}]},
        ],
        "materials": [{"name": "brick"}, {}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3",
             "min": [-0.5, -0.5, -0.5], "max": [0.5, 0.5, 0.5]},
            {"bufferView": 1, "componentType": 5123, "count": 18, "type": "SCALAR"},
            {"bufferView": 1, "byteOffset": 36, "componentType": 5123, "count": 18, "type": "SCALAR"},
            {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC3",
             "min": [0, 0, 0], "max": [1, 1, 0]},
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 96, "target": 34962},
            {"buffer": 0, "byteOffset": 96, "byteLength": 72, "target": 34963},
            {"buffer": 0, "byteOffset": 168, "byteLength": 48, "target": 34962},
        ],
        "buffers": [{"byteLength": len(buf), "uri": buffer_uri(buf)}],
    }
    return json.dumps(doc, indent=1) + "\n", buf


def gltf():
    text, _ = gltf_doc(lambda b: "data:application/octet-stream;base64," + base64.b64encode(b).decode())
    write("hierarchy_embedded.gltf", text)
    text, buf = gltf_doc(lambda b: "hierarchy%20external.bin")
    write("hierarchy_external.gltf", text)
    write("hierarchy external.bin", buf)


if __name__ == "__main__":
    obj()
    ply_ascii()
    ply_binary_le()
    ply_binary_be()
    stl()
    gltf()
