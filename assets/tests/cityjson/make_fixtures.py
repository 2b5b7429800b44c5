#!/usr/bin/env python3
"""Writes the small CityJSON fixtures in this folder (see ../LICENSE.md). Standard library only.

Run from anywhere: python3 assets/tests/cityjson/make_fixtures.py
Every shape is built here from coordinates; nothing is copied from elsewhere.
"""
import json
import os

HERE = os.path.dirname(os.path.abspath(__file__))

# Unit cube corners, compressed with scale 0.001: corner i has bit 0 = x (east),
# bit 1 = y (north), bit 2 = z (up).
CUBE_V = [[(i & 1) * 1000, ((i >> 1) & 1) * 1000, ((i >> 2) & 1) * 1000] for i in range(8)]
# Counter-clockwise seen from outside: -x, +x, -y, +y, -z (ground), +z (roof).
CUBE_QUADS = [(0, 4, 6, 2), (1, 3, 7, 5), (0, 1, 5, 4), (2, 6, 7, 3), (0, 2, 3, 1), (4, 5, 7, 6)]


def write(name, doc):
    with open(os.path.join(HERE, name), "w", newline="\n") as f:
        json.dump(doc, f)
        f.write("\n")


def cube():
    """A Solid unit cube (LoD 2.2, semantics) with a transform whose translate is not whole
    metres, plus a lower-LoD footprint that must not be read."""
    shell = [[list(q)] for q in CUBE_QUADS]
    write("cube_solid.city.json", {
        "type": "CityJSON",
        "version": "2.0",
        "transform": {"scale": [0.001, 0.001, 0.001], "translate": [1000.25, 2000.75, -3.5]},
        "metadata": {"referenceSystem": "https://www.opengis.net/def/crs/EPSG/0/7415"},
        "CityObjects": {
            "cube-1": {
                "type": "Building",
                "attributes": {"storeys": 1, "name": "unit cube"},
                "geometry": [
                    {"type": "MultiSurface", "lod": "0", "boundaries": [[[0, 1, 3, 2]]]},
                    {
                        "type": "Solid",
                        "lod": "2.2",
                        "boundaries": [shell],
                        "semantics": {
                            "surfaces": [
                                {"type": "WallSurface"},
                                {"type": "GroundSurface"},
                                {"type": "RoofSurface"},
                            ],
                            "values": [[0, 0, 0, 0, 1, 2]],
                        },
                    },
                ],
            },
            "no-geometry": {"type": "Building"},
        },
        "vertices": CUBE_V,
    })


def holes():
    """CityJSON 1.0 style (no transform, real coordinates, numeric LoD): a MultiSurface of
    two 4 m x 4 m squares with 2 m x 2 m holes (one hole clockwise as the spec asks, one
    given counter-clockwise), a zero-area sliver and a two-point ring, which are skipped."""
    x0, y0, z = 85000.0, 447000.0, 2.0
    v = []

    def square(x, y, s):
        start = len(v)
        v.extend([[x0 + x, y0 + y, z], [x0 + x + s, y0 + y, z],
                  [x0 + x + s, y0 + y + s, z], [x0 + x, y0 + y + s, z]])
        return list(range(start, start + 4))

    a_outer, a_hole = square(0, 0, 4), square(1, 1, 2)
    b_outer, b_hole = square(10, 0, 4), square(11, 1, 2)
    a_hole = a_hole[::-1]  # clockwise seen from above
    line = len(v)
    v.extend([[x0 + 20, y0, z], [x0 + 21, y0, z], [x0 + 22, y0, z]])
    write("holes_v1.city.json", {
        "type": "CityJSON",
        "version": "1.0",
        "CityObjects": {
            "square-1": {
                "type": "LandUse",
                "attributes": {"function": "test"},
                "geometry": [{
                    "type": "MultiSurface",
                    "lod": 1,
                    "boundaries": [
                        [a_outer, a_hole],
                        [b_outer, b_hole],
                        [[line, line + 1, line + 2]],
                        [[line, line + 1, line]],
                    ],
                }],
            },
        },
        "vertices": v,
    })


def instances():
    """A unit tetrahedron template placed three times: translated, rotated 90 degrees about
    up, and mirrored in x (which must not turn it inside out); a file-level instance
    without templates is tested inline."""
    tet = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    faces = [[[0, 2, 1]], [[0, 1, 3]], [[0, 3, 2]], [[1, 2, 3]]]

    def inst(ref, m):
        return {"type": "GeometryInstance", "template": 0, "boundaries": [ref],
                "transformationMatrix": m}

    ident = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
    rot = [0, -1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
    mirror = [-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
    write("instances.city.json", {
        "type": "CityJSON",
        "version": "2.0",
        "transform": {"scale": [0.01, 0.01, 0.01], "translate": [100.0, 200.0, 0.0]},
        "geometry-templates": {
            "templates": [{"type": "Solid", "lod": "2", "boundaries": [faces]}],
            "vertices-templates": tet,
        },
        "CityObjects": {
            "tree-a": {"type": "SolitaryVegetationObject", "geometry": [inst(0, ident)]},
            "tree-b": {"type": "SolitaryVegetationObject", "geometry": [inst(1, rot)]},
            "tree-c": {"type": "SolitaryVegetationObject", "geometry": [inst(2, mirror)]},
        },
        "vertices": [[0, 0, 0], [1000, 0, 0], [0, 1000, 0]],
    })


cube()
holes()
instances()
