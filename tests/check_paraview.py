#!/usr/bin/env python3
"""Does ParaView's default XDMF reader read a thermogran result whole?

Two steps, because ParaView's Python and the one with h5py are usually different
interpreters:

    pvpython tests/check_paraview.py dump DIR OUT.json
        opens DIR/particles.xdmf and DIR/walls.xdmf with Xdmf3ReaderS (the reader
        ParaView 5.11 picks for .xdmf files) and writes, for every time step, the points
        and every point and cell array it delivers, per block.

    python tests/check_paraview.py compare DIR OUT.json
        (h5py + numpy) checks that every frame of DIR/result.h5 is there at its time, that
        every dataset of every particle and wall frame arrived as an array (under its XDMF
        name: a wall's `temperature` is `wall_temperature`) with exactly the values h5py
        reads, and that the points are the positions (vertices). Exits non-zero with one
        line per failure.
"""

import json
import math
import sys


def dump(directory, out):
    from paraview import servermanager
    from paraview.simple import Xdmf3ReaderS

    def arrays(data):
        res = {}
        for kind, fields in (("point", data.GetPointData()), ("cell", data.GetCellData())):
            for i in range(fields.GetNumberOfArrays()):
                a = fields.GetArray(i)
                if a is None:
                    continue
                n, c = a.GetNumberOfTuples(), a.GetNumberOfComponents()
                res[a.GetName()] = {
                    "center": kind,
                    "components": c,
                    "values": [a.GetComponent(t, k) if c > 1 else a.GetTuple1(t)
                               for t in range(n) for k in range(c)],
                }
        pts = data.GetPoints()
        points = []
        if pts is not None:
            for t in range(pts.GetNumberOfPoints()):
                points.extend(pts.GetPoint(t))
        return {"points": points, "cells": data.GetNumberOfCells(), "arrays": res}

    def blocks(data, name="", found=None):
        found = {} if found is None else found
        if hasattr(data, "GetNumberOfBlocks"):
            # blocks by position ("0", "0/1", ...): the reader leaves the names empty
            for i in range(data.GetNumberOfBlocks()):
                b = data.GetBlock(i)
                if b is not None:
                    blocks(b, f"{name}/{i}" if name else str(i), found)
        elif hasattr(data, "GetNumberOfPartitions"):
            # a multi-piece block: its pieces by position as well
            for i in range(data.GetNumberOfPartitions()):
                piece = data.GetPartition(i)
                if piece is not None:
                    blocks(piece, f"{name}/{i}" if name else str(i), found)
        else:
            found[name] = arrays(data)
        return found

    result = {}
    for key, fname in (("particles", "particles.xdmf"), ("walls", "walls.xdmf")):
        reader = Xdmf3ReaderS(FileName=[f"{directory}/{fname}"])
        reader.UpdatePipelineInformation()
        frames = []
        for t in reader.TimestepValues:
            reader.UpdatePipeline(t)
            frames.append({"time": t, "blocks": blocks(servermanager.Fetch(reader))})
        result[key] = frames
    with open(out, "w") as f:
        json.dump(result, f)


def compare(directory, dumped):
    import h5py
    import numpy as np

    with open(dumped) as f:
        pv = json.load(f)
    errors = []
    h5 = h5py.File(f"{directory}/result.h5", "r")

    def same(a, b):
        a = np.asarray(a, dtype=np.float64).ravel()
        b = np.asarray(b, dtype=np.float64).ravel()
        return a.shape == b.shape and bool(np.all((a == b) | (np.isnan(a) & np.isnan(b))))

    def frames_of(group, pv_frames, what):
        """(name, h5 group, ParaView frame at its time) of every frame of the group."""
        for name in sorted(group):
            g = group[name]
            t = float(g.attrs["time"])
            hits = [f for f in pv_frames if math.isclose(f["time"], t, rel_tol=0, abs_tol=1e-12)]
            if hits:
                yield name, g, hits[0]
            else:
                errors.append(f"{what} frame {name} (t = {t}): no such time step in ParaView")

    def check_frame(where, block, group, names, points):
        if block is None:
            errors.append(f"{where}: not delivered by the reader")
            return
        if not same(block["points"], group[points][()]):
            errors.append(f"{where}: points differ from {points}")
        for ds in group:
            if ds in ("index", points):
                continue
            name = names.get(ds, ds)
            got = block["arrays"].get(name)
            if got is None:
                errors.append(f"{where}: dataset {ds} is missing as array {name!r}"
                              f" (the reader gave {sorted(block['arrays'])})")
            elif not same(got["values"], group[ds][()]):
                errors.append(f"{where}: array {name!r} differs from dataset {ds}")

    particles = h5["particles/frames"]
    for name, g, f in frames_of(particles, pv["particles"], "particle"):
        block = next(iter(f["blocks"].values()), None)
        if int(g.attrs["count"]) == 0:
            if block is not None and block["points"]:
                errors.append(f"particle frame {name}: empty in the file, not in ParaView")
            continue
        check_frame(f"particle frame {name}", block, g, {}, "position")
    # walls.xdmf has one temporal collection per mesh, in this order: the reader's blocks
    import xml.etree.ElementTree as ET
    domain = ET.parse(f"{directory}/walls.xdmf").getroot().find("Domain")
    order = [g.get("Name") for g in domain.findall("Grid")]
    meshes = sorted(h5["walls"])
    if sorted(order) != meshes:
        errors.append(f"walls.xdmf lists the meshes {order}, result.h5 has {meshes}")
    for mesh in meshes:
        for name, g, f in frames_of(h5[f"walls/{mesh}/frames"], pv["walls"], f"wall {mesh}"):
            blocks = f["blocks"]
            # one mesh: the reader delivers the grid itself, not a block of a multiblock
            if len(order) > 1:
                key = str(order.index(mesh)) if mesh in order else None
                # the meshes are the pieces of one block, in the file's order
                block = next((b for k, b in blocks.items() if k.split("/")[-1] == key), None)
            else:
                block = next(iter(blocks.values()), None)
            check_frame(f"wall {mesh} frame {name}", block, g,
                        {"temperature": "wall_temperature"}, "vertices")
    n_frames = len(particles)
    print(f"check_paraview: {n_frames} particle frames, {len(meshes)} meshes compared")
    for e in errors:
        print(e, file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    if len(sys.argv) != 4 or sys.argv[1] not in ("dump", "compare"):
        sys.exit(__doc__)
    if sys.argv[1] == "dump":
        dump(sys.argv[2], sys.argv[3])
    else:
        sys.exit(compare(sys.argv[2], sys.argv[3]))
