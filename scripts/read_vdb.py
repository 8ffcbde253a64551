"""Reads a .vdb file with OpenVDB's own Python module (Debian's python3-openvdb) and
prints what the tests compare, as JSON: the file's metadata, and per grid its type, its
metadata, where its transform puts voxels (0, 0, 0) and (1, 1, 1), and every active voxel
as [i, j, k, value] (value a number, or three for a vector grid)."""
import json
import sys

import pyopenvdb as vdb


def plain(v):
    if isinstance(v, (list, tuple)):
        return [plain(x) for x in v]
    if isinstance(v, (bool, int, float, str)):
        return v
    try:
        return [plain(x) for x in v]
    except TypeError:
        return str(v)


grids, meta = vdb.readAll(sys.argv[1])
out = {"metadata": {k: plain(v) for k, v in meta.items()}, "grids": {}}
for g in grids:
    voxels = []
    for item in g.iterOnValues():
        if item.count != 1:
            sys.exit(f"grid {g.name}: an active tile of {item.count} voxels")
        voxels.append(list(item.min) + [plain(item.value)])
    out["grids"][g.name] = {
        "type": g.valueTypeName,
        "class": g.gridClass,
        "background": plain(g.background),
        "active": g.activeVoxelCount(),
        "metadata": {k: plain(v) for k, v in g.metadata.items()},
        "voxel_000": list(g.transform.indexToWorld((0, 0, 0))),
        "voxel_111": list(g.transform.indexToWorld((1, 1, 1))),
        "voxels": voxels,
    }
print(json.dumps(out))
