#!/usr/bin/env python3
"""Convert a binary (or ASCII) STL file to ASCII STL, which is the only STL flavour that
LIGGGHTS' `fix mesh/surface` reads. Coordinates are written with 9 significant digits,
enough to reproduce the binary file's f32 values exactly, so both codes see the same
triangles. Usage: stl_to_ascii.py IN.stl OUT.stl"""
import struct
import sys


def read_stl(path):
    data = open(path, "rb").read()
    if len(data) >= 84:
        (n,) = struct.unpack_from("<I", data, 80)
        if len(data) == 84 + 50 * n:  # binary: detected by size, not by the `solid` keyword
            tris = []
            for k in range(n):
                v = struct.unpack_from("<12f", data, 84 + 50 * k)
                tris.append((v[0:3], v[3:6], v[6:9], v[9:12]))
            return tris
    tris, verts, normal = [], [], None
    for line in data.decode("ascii").splitlines():
        w = line.split()
        if w[:2] == ["facet", "normal"]:
            normal, verts = tuple(map(float, w[2:5])), []
        elif w[:1] == ["vertex"]:
            verts.append(tuple(map(float, w[1:4])))
        elif w[:1] == ["endfacet"]:
            tris.append((normal, verts[0], verts[1], verts[2]))
    return tris


def main():
    src, dst = sys.argv[1], sys.argv[2]
    tris = read_stl(src)
    if not tris:
        sys.exit(f"{src}: no triangles")
    with open(dst, "w") as f:
        f.write("solid converted\n")
        for n, a, b, c in tris:
            f.write(" facet normal %.9e %.9e %.9e\n  outer loop\n" % tuple(n))
            for p in (a, b, c):
                f.write("   vertex %.9e %.9e %.9e\n" % tuple(p))
            f.write("  endloop\n endfacet\n")
        f.write("endsolid converted\n")
    print(f"{src} -> {dst}: {len(tris)} triangles")


if __name__ == "__main__":
    main()
