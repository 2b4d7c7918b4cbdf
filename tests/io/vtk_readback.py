#!/usr/bin/env python3
"""Reads saddle's .vtp and .glb meshes back with VTK's own readers (vtkXMLPolyDataReader,
vtkGLTFReader) and compares every array with the binary PLY of the same extraction, parsed
here with numpy: three independent readers must see the same surface, bit for bit.

Usage: vtk_readback.py SADDLE TEST_DATA_DIR. Exits 77 (ctest: skipped) with a message when
VTK's Python bindings (Debian: python3-vtk9) are missing.
"""
import os
import subprocess
import sys
import tempfile

try:
    import numpy as np
    import vtk
    from vtk.util.numpy_support import vtk_to_numpy
except ImportError as e:  # pragma: no cover - depends on the machine
    print(f"SKIP: VTK's Python bindings are not installed ({e}); apt-get install python3-vtk9")
    sys.exit(77)

SADDLE, DATA = sys.argv[1], sys.argv[2]
BUCKY = [os.path.join(DATA, "real", "bucky", "Bucky.raw"), "--dims", "32", "32", "32", "--type", "uint8"]
failures = []


def check(condition, what):
    if not condition:
        failures.append(what)
        print("FAIL:", what)


def extract(directory, name, *flags):
    out = os.path.join(directory, name)
    subprocess.run([SADDLE, "extract", "-q", *BUCKY, "-o", out, *flags], check=True)
    return out


def read_ply(path):
    """Binary little-endian PLY as written by saddle: float vertex properties, uchar/uint faces."""
    with open(path, "rb") as f:
        data = f.read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().splitlines()
    vertices = faces = 0
    names = []
    for line in header:
        words = line.split()
        if words[:2] == ["element", "vertex"]:
            vertices = int(words[2])
        elif words[:2] == ["element", "face"]:
            faces = int(words[2])
        elif words[:2] == ["property", "float"]:
            names.append(words[2])
    record = np.dtype([(n, "<f4") for n in names])
    v = np.frombuffer(data, dtype=record, count=vertices, offset=end)
    f = np.frombuffer(data, dtype=np.dtype([("n", "u1"), ("i", "<u4", 3)]), count=faces,
                      offset=end + vertices * record.itemsize)
    check(bool((f["n"] == 3).all()), "PLY faces are triangles")
    fields = lambda *keys: np.stack([v[k] for k in keys], axis=1)
    return {"points": fields("x", "y", "z"), "normals": fields("nx", "ny", "nz"),
            "values": v["value"].copy(), "triangles": f["i"].astype(np.int64)}


def triangles_of(polydata):
    polys = polydata.GetPolys()
    offsets = vtk_to_numpy(polys.GetOffsetsArray())
    check(bool((np.diff(offsets) == 3).all()), "every cell is a triangle")
    return vtk_to_numpy(polys.GetConnectivityArray()).astype(np.int64).reshape(-1, 3)


def compare(label, polydata, ply, normals_name, values_name):
    check(np.array_equal(vtk_to_numpy(polydata.GetPoints().GetData()), ply["points"]), f"{label}: points")
    check(np.array_equal(triangles_of(polydata), ply["triangles"]), f"{label}: triangles")
    point_data = polydata.GetPointData()
    normals = point_data.GetNormals()
    check(normals is not None and normals.GetName() == normals_name, f"{label}: active normals {normals_name}")
    if normals is not None:
        # vtkGLTFReader normalises NORMAL again (float rounding: an ulp or two); the exact bits
        # are checked by tests/io/mesh_export_checks.cpp.
        got = vtk_to_numpy(normals)
        exact = label == "vtp"
        check(np.array_equal(got, ply["normals"]) if exact else np.allclose(got, ply["normals"], rtol=0, atol=3e-7),
              f"{label}: normals")
    values = point_data.GetArray(values_name)
    check(values is not None, f"{label}: array {values_name}")
    if values is not None:
        check(np.array_equal(vtk_to_numpy(values), ply["values"]), f"{label}: values")


def glb_polydata(path):
    reader = vtk.vtkGLTFReader()
    reader.SetFileName(path)
    reader.Update()
    blocks = reader.GetOutput()
    iterator = blocks.NewIterator()
    iterator.InitTraversal()
    found = []
    while not iterator.IsDoneWithTraversal():
        found.append(iterator.GetCurrentDataObject())
        iterator.GoToNextItem()
    return found


def main():
    with tempfile.TemporaryDirectory(prefix="saddle-vtk-") as d:
        ply = read_ply(extract(d, "b.ply", "--iso", "128", "--normals", "--values"))
        check(len(ply["triangles"]) > 1000, "Bucky at 128 has a surface")

        reader = vtk.vtkXMLPolyDataReader()
        reader.SetFileName(extract(d, "b.vtp", "--iso", "128", "--normals", "--values"))
        reader.Update()
        check(reader.GetErrorCode() == 0, "vtkXMLPolyDataReader reports no error")
        vtp = reader.GetOutput()
        compare("vtp", vtp, ply, "Normals", "value")
        scalars = vtp.GetPointData().GetScalars()
        check(scalars is not None and scalars.GetName() == "value", "vtp: 'value' is the active scalars")

        found = glb_polydata(extract(d, "b.glb", "--iso", "128", "--normals", "--values"))
        check(len(found) == 1, f"glb: one polydata (got {len(found)})")
        if found:
            compare("glb", found[0], ply, "NORMAL", "_VALUE")
            bounds = found[0].GetBounds()
            lo, hi = ply["points"].min(axis=0), ply["points"].max(axis=0)
            check(np.array_equal(np.array(bounds[0::2], dtype=np.float32), lo) and
                  np.array_equal(np.array(bounds[1::2], dtype=np.float32), hi), "glb: bounds")

        # No surface at all (above every sample): both files still open, empty.
        reader = vtk.vtkXMLPolyDataReader()
        reader.SetFileName(extract(d, "e.vtp", "--iso", "300"))
        reader.Update()
        check(reader.GetErrorCode() == 0 and reader.GetOutput().GetNumberOfPoints() == 0, "empty vtp reads back")
        empty = glb_polydata(extract(d, "e.glb", "--iso", "300"))
        check(sum(p.GetNumberOfPoints() for p in empty) == 0, "empty glb reads back without points")

    if failures:
        print(f"{len(failures)} check(s) failed")
        sys.exit(1)
    print("VTK read back saddle's .vtp and .glb exactly")


main()
