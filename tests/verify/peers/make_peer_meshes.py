#!/usr/bin/python3
"""Writes the peer-mesh fixtures for tests/verify/peer_meshes_test.cpp.

Builds small volumes (single ambiguous MC33 cells embedded in a 4x4x4 grid padded with white, a
white-noise volume and a sphere), meshes each with VTK (vtkMarchingCubes, vtkFlyingEdges3D) and
scikit-image (measure.marching_cubes, methods "lorensen" and "lewiner"), and writes

  tests/data/verify/peers/<name>.f64        raw little-endian float64 samples, x fastest
  tests/data/verify/peers/<name>.<peer>.ply ASCII PLY, positions in index coordinates
  tests/data/verify/peers/peers.json        what each fixture is

Run it with Debian's Python (the one python3-vtk9 and python3-skimage install into):
  apt-get install -y python3-vtk9 python3-skimage
  /usr/bin/python3 tests/verify/peers/make_peer_meshes.py
CI does not run this script; the tests read the committed fixtures.

scikit-image indexes a C-order array as (z, y, x), so its vertices come back in (z, y, x) order;
they are reordered to (x, y, z). Its faces follow the left-hand rule in (z, y, x) (its docs say
so), which is the right-hand rule in (x, y, z), so the winding is kept as it is.
"""
import json
import os
import sys

import numpy as np
import skimage
import vtk
from skimage import measure
from vtk.util import numpy_support

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.normpath(os.path.join(HERE, "..", "..", "data", "verify", "peers"))

# Single cells (corner order n = x + 2y + 4z) from tests/data/cases/cells.txt, high-margin ones.
CELLS = [
    ("mc33_4_1_1", "4.1.1", "cells.txt [representative 4.1.1]",
     [0.809, 0.691, -0.062, 0.908, 0.906, -0.651, 0.97, 0.966], 0.0),
    ("mc33_4_1_2", "4.1.2", "cells.txt [CGAL MC_4_TUNNEL]",
     [-7.70146936482581, 12.7611835388515, -5.44023748418735, -11.7240576326183, -3.21868369245987,
      -4.46952393442309, 15.605195059318, -9.23038948829007], -1.766),
    ("mc33_6_1_2", "6.1.2", "cells.txt [representative 6.1.2]",
     [0.733, -0.858, 0.313, 0.213, -0.087, 0.241, -0.922, 0.115], 0.0),
    ("mc33_7_4_2", "7.4.2", "cells.txt [CGAL MC_7_TUNNEL]",
     [-3.42744283804455, 2.30448107596369, 4.48110777981235, -3.5108781440565, 0.621278122151001,
      -1.04182240925489, -1.95551129669134, -6.44976786808517], -0.6),
    ("mc33_10_1_2", "10.1.2", "cells.txt [CGAL MC_10_TUNNEL]",
     [-0.1, 10.8, 2.0, -8.2, -6.11, 1.8, 10.2, -0.18], 1.10918),
    ("mc33_12_1_2", "12.1.2", "cells.txt [CGAL MC_12_TUNNEL]",
     [-3.37811990337124, 4.38700713005133, 2.54344310345736, -4.21025867362045, 0.473258332744286,
      -1.49950251870885, 7.8765872437948, -1.00233824192217], 0.0708),
    ("mc33_13_5_2", "13.5.2", "cells.txt [CGAL MC_13_TUNNEL]",
     [2.7474251608749, -6.92460546400188, -12.5297639669456, 14.6950568276448, -3.39187542578189,
      2.52228314017858, 0.431517989649243, -10.0732624062474], -1.3064),
]


def embedded_cell(values, iso):
    """4x4x4 grid (array shape (z, y, x)), the cell at (1,1,1), everything else white. With
    more than four black corners the cell is negated first (same surface, fewer black samples)."""
    v = np.array(values, dtype=np.float64)
    if np.count_nonzero(v >= iso) > 4:
        v, iso = -v, -iso
    pad = iso - (v.max() - v.min())
    a = np.full((4, 4, 4), pad, dtype=np.float64)
    for n in range(8):
        x, y, z = n & 1, (n >> 1) & 1, (n >> 2) & 1
        a[1 + z, 1 + y, 1 + x] = v[n]
    return a, iso


def sphere():
    n = 16
    z, y, x = np.mgrid[0:n, 0:n, 0:n].astype(np.float64)
    c = (7.3, 7.6, 7.9)
    # Positive inside: black is the ball, normals should point outward (toward decreasing).
    return 5.2 - np.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2), 0.0


def noise():
    rng = np.random.default_rng(20240612)
    return rng.uniform(-1.0, 1.0, size=(9, 10, 11)), 0.0  # (z, y, x): dims 11 x 10 x 9


def vtk_image(a):
    nz, ny, nx = a.shape
    img = vtk.vtkImageData()
    img.SetDimensions(nx, ny, nz)
    img.SetOrigin(0, 0, 0)
    img.SetSpacing(1, 1, 1)
    arr = numpy_support.numpy_to_vtk(a.ravel(order="C"), deep=True, array_type=vtk.VTK_DOUBLE)
    img.GetPointData().SetScalars(arr)
    return img


def vtk_mesh(filter_class, a, iso):
    f = filter_class()
    f.SetInputData(vtk_image(a))
    f.SetValue(0, iso)
    f.ComputeNormalsOff()
    f.ComputeGradientsOff()
    f.ComputeScalarsOff()
    f.Update()
    poly = f.GetOutput()
    points = numpy_support.vtk_to_numpy(poly.GetPoints().GetData()) if poly.GetNumberOfPoints() else np.zeros((0, 3))
    cells = numpy_support.vtk_to_numpy(poly.GetPolys().GetData()) if poly.GetNumberOfPolys() else np.zeros(0, int)
    faces = cells.reshape(-1, 4)
    assert (faces[:, 0] == 3).all()
    return points.astype(np.float32), faces[:, 1:].astype(np.int64)


def skimage_mesh(method, a, iso):
    verts, faces, _, _ = measure.marching_cubes(a, level=iso, method=method)
    return verts[:, ::-1].astype(np.float32), faces.astype(np.int64)


PEERS = {
    "vtk_mc": lambda a, iso: vtk_mesh(vtk.vtkMarchingCubes, a, iso),
    "vtk_flying_edges": lambda a, iso: vtk_mesh(vtk.vtkFlyingEdges3D, a, iso),
    "skimage_lorensen": lambda a, iso: skimage_mesh("lorensen", a, iso),
    "skimage_lewiner": lambda a, iso: skimage_mesh("lewiner", a, iso),
}


def write_ply(path, points, faces):
    with open(path, "w", newline="\n") as f:
        f.write("ply\nformat ascii 1.0\n")
        f.write(f"element vertex {len(points)}\nproperty float x\nproperty float y\nproperty float z\n")
        f.write(f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
        for p in points:
            f.write(f"{p[0]:.9g} {p[1]:.9g} {p[2]:.9g}\n")
        for t in faces:
            f.write(f"3 {t[0]} {t[1]} {t[2]}\n")


def main():
    os.makedirs(OUT, exist_ok=True)
    fixtures = []
    volumes = [(name, embedded_cell(v, iso), config, source) for name, config, source, v, iso in CELLS]
    volumes.append(("sphere", sphere(), None, "distance field of a ball of radius 5.2"))
    volumes.append(("noise", noise(), None, "uniform white noise in [-1, 1], seed 20240612"))
    for name, (a, iso), config, source in volumes:
        nz, ny, nx = a.shape
        a.astype("<f8").tofile(os.path.join(OUT, f"{name}.f64"))
        entry = {"name": name, "volume": f"{name}.f64", "dims": [nx, ny, nz], "iso": iso, "source": source,
                 "meshes": {}}
        if config:
            entry["config"] = config
            entry["cell"] = [1, 1, 1]
        for peer, make in PEERS.items():
            points, faces = make(a, iso)
            file = f"{name}.{peer}.ply"
            write_ply(os.path.join(OUT, file), points, faces)
            entry["meshes"][peer] = {"file": file, "vertices": int(len(points)), "triangles": int(len(faces))}
        fixtures.append(entry)
    # A triangle soup (every triangle with its own three vertices), as STL-minded tools write:
    # verify must report it as unwelded and still check the topology after welding.
    a, iso = sphere()
    points, faces = PEERS["vtk_mc"](a, iso)
    soup = points[faces.reshape(-1)]
    write_ply(os.path.join(OUT, "sphere.vtk_mc_soup.ply"), soup, np.arange(len(soup)).reshape(-1, 3))
    fixtures[-2]["meshes"]["vtk_mc_soup"] = {"file": "sphere.vtk_mc_soup.ply", "vertices": int(len(soup)),
                                             "triangles": int(len(faces))}
    meta = {"generator": "tests/verify/peers/make_peer_meshes.py",
            "versions": {"vtk": vtk.vtkVersion.GetVTKVersion(), "scikit-image": skimage.__version__},
            "fixtures": fixtures}
    with open(os.path.join(OUT, "peers.json"), "w") as f:
        json.dump(meta, f, indent=1)
        f.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
