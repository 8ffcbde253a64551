"""Reads a .vtu file with VTK's own reader and prints what the tests compare, as JSON:
the point and cell counts, the cell types, each cell's corner points, and the cell data."""
import json
import sys

from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

reader = vtkXMLUnstructuredGridReader()
reader.SetFileName(sys.argv[1])
reader.Update()
if reader.GetErrorCode() != 0:
    sys.exit(f"VTK could not read {sys.argv[1]}")
grid = reader.GetOutput()
cells = grid.GetNumberOfCells()
points = grid.GetPoints()
out = {
    "points": grid.GetNumberOfPoints(),
    "cells": cells,
    "types": sorted({grid.GetCellType(c) for c in range(cells)}),
    "corners": [],
    "arrays": {},
}
for c in range(min(cells, int(sys.argv[2]) if len(sys.argv) > 2 else cells)):
    ids = grid.GetCell(c).GetPointIds()
    out["corners"].append([list(points.GetPoint(ids.GetId(k))) for k in range(ids.GetNumberOfIds())])
data = grid.GetCellData()
for a in range(data.GetNumberOfArrays()):
    arr = data.GetArray(a)
    comps = arr.GetNumberOfComponents()
    vals = [arr.GetComponent(t, k) for t in range(arr.GetNumberOfTuples()) for k in range(comps)]
    out["arrays"][arr.GetName()] = {
        "components": comps,
        "values": [v if v == v else None for v in vals],
    }
print(json.dumps(out))
