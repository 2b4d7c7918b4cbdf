#!/usr/bin/python3
"""Runs the peers' extractors on the real volumes in tests/data/real and asks `saddle verify`
what it thinks of their meshes (and of saddle's own, for reference).

  bench/verify_peers.py SADDLE_BINARY OUT_DIR

Needs Debian's python3-vtk9 and python3-skimage (not needed by the tests or CI). Peers mesh
in index coordinates (spacing 1, origin 0) and `saddle verify --index-coords` checks them
against the same samples read by saddle's own readers. Prints a Markdown table.
"""
import gzip, json, os, struct, subprocess, sys, zlib

import numpy as np
import vtk
from vtk.util import numpy_support
from skimage import measure

HERE = os.path.dirname(os.path.abspath(__file__))
DATA = os.path.abspath(os.path.join(HERE, "..", "tests", "data", "real"))

# (file, layout flags for saddle, vtk reader, threshold)
VOLUMES = [
    ("bucky/Bucky.raw", ["--dims", "32", "32", "32", "--type", "uint8"], None, 128),
    ("nucleon/nucleon.nrrd", [], vtk.vtkNrrdReader, 128),
    ("headsq/quarter.nhdr", [], None, 1150),
    ("HeadMRVolume/HeadMRVolume.mhd", [], vtk.vtkMetaImageReader, 100),
    ("ironProt/ironProt.vtk", [], vtk.vtkStructuredPointsReader, 128),
    ("carotid/carotid.vtk", [], vtk.vtkStructuredPointsReader, 200),
    ("hydrogen/hydrogen.vti", [], vtk.vtkXMLImageDataReader, 0.05),
    ("avg152T1/avg152T1_RL_nifti.nii.gz", [], vtk.vtkNIFTIImageReader, 100),
    ("frogtissue/frogtissue.mhd", [], vtk.vtkMetaImageReader, 2.5),
]


def load(path, reader_cls):
    """Samples as a (nz, ny, nx) array, x fastest, as saddle reads them. Simple layouts are
    read directly (VTK's NRRD reader needs MPI here; its NIfTI reader reorients)."""
    d = os.path.dirname(path)
    if path.endswith("Bucky.raw"):
        return np.fromfile(path, dtype=np.uint8).reshape(32, 32, 32)
    if path.endswith("nucleon.nrrd"):
        return np.fromfile(os.path.join(d, "nucleon.raw"), dtype=np.uint8).reshape(41, 41, 41)
    if path.endswith("quarter.nhdr"):
        return np.concatenate([np.fromfile(os.path.join(d, f"quarter.{i}"), dtype="<i2").reshape(1, 64, 64)
                               for i in range(1, 94)])
    if path.endswith("HeadMRVolume.mhd"):
        return np.fromfile(os.path.join(d, "HeadMRVolume.raw"), dtype=np.uint8).reshape(42, 62, 48)
    if path.endswith("frogtissue.mhd"):
        raw = zlib.decompress(open(os.path.join(d, "frogtissue.zraw"), "rb").read())
        return np.frombuffer(raw, dtype=np.uint8).reshape(136, 470, 500)
    if path.endswith(".nii.gz"):
        raw = gzip.open(path).read()
        e = "<" if struct.unpack("<i", raw[0:4])[0] == 348 else ">"
        dims = struct.unpack(e + "8h", raw[40:56])
        offset = int(struct.unpack(e + "f", raw[108:112])[0])
        nx, ny, nz = dims[1], dims[2], dims[3]
        return np.frombuffer(raw[offset:offset + nx * ny * nz], dtype=np.uint8).reshape(nz, ny, nx)
    r = reader_cls()
    r.SetFileName(path)
    r.Update()
    img = r.GetOutput()
    nx, ny, nz = img.GetDimensions()
    scalars = img.GetPointData().GetScalars()
    a = numpy_support.vtk_to_numpy(scalars)
    if a.ndim > 1:
        a = a[:, 0]
    return a.reshape(nz, ny, nx)


def write_ply(path, verts, faces):
    with open(path, "w") as f:
        f.write(f"ply\nformat ascii 1.0\nelement vertex {len(verts)}\nproperty float x\nproperty float y\n"
                f"property float z\nelement face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
        for v in verts:
            f.write(f"{v[0]:.9g} {v[1]:.9g} {v[2]:.9g}\n")
        for t in faces:
            f.write(f"3 {t[0]} {t[1]} {t[2]}\n")


def vtk_mesh(arr, iso, cls):
    nz, ny, nx = arr.shape
    img = vtk.vtkImageData()
    img.SetDimensions(nx, ny, nz)
    flat = np.ascontiguousarray(arr.astype(np.float32).ravel())
    img.GetPointData().SetScalars(numpy_support.numpy_to_vtk(flat, deep=1))
    f = cls()
    f.SetInputData(img)
    f.SetValue(0, iso)
    f.ComputeNormalsOff()
    f.Update()
    out = f.GetOutput()
    verts = numpy_support.vtk_to_numpy(out.GetPoints().GetData()) if out.GetNumberOfPoints() else np.zeros((0, 3))
    polys = numpy_support.vtk_to_numpy(out.GetPolys().GetData()).reshape(-1, 4)[:, 1:] if out.GetNumberOfPolys() else []
    return verts, polys


def skimage_mesh(arr, iso, method):
    verts, faces, _, _ = measure.marching_cubes(arr.astype(np.float32), level=iso, method=method)
    return verts[:, ::-1], faces  # (z, y, x) -> (x, y, z)


def main():
    saddle, out = sys.argv[1], sys.argv[2]
    os.makedirs(out, exist_ok=True)
    rows = []
    for rel, flags, reader, iso0 in VOLUMES:
      path = os.path.join(DATA, rel)
      arr = load(path, reader)
      # Integer data: an integer threshold (ties on samples) and one halfway between integers.
      isos = [iso0, iso0 + 0.5] if float(iso0).is_integer() else [iso0]
      for iso in isos:
        name = os.path.basename(rel).split(".")[0] + f"-{iso:g}"
        meshes = {
            "vtkMarchingCubes": lambda: vtk_mesh(arr, iso, vtk.vtkMarchingCubes),
            "vtkFlyingEdges3D": lambda: vtk_mesh(arr, iso, vtk.vtkFlyingEdges3D),
            "skimage lorensen": lambda: skimage_mesh(arr, iso, "lorensen"),
            "skimage lewiner": lambda: skimage_mesh(arr, iso, "lewiner"),
        }
        results = {}
        for tool, make in meshes.items():
            verts, faces = make()
            mesh = os.path.join(out, f"{name}-{tool.replace(' ', '-')}.ply")
            write_ply(mesh, verts, faces)
            report = os.path.join(out, f"{name}-{tool.replace(' ', '-')}.json")
            # The peers mesh in index coordinates.
            cmd = [saddle, "verify", path, *flags, "--index-coords",
                   "--iso", str(iso), mesh, "--json", report, "--normals", "either", "--skip-geometry"]
            subprocess.run(cmd, capture_output=True, text=True)
            results[tool] = json.load(open(report))
        # saddle itself, through the CLI.
        own = os.path.join(out, f"{name}-saddle.ply")
        subprocess.run([saddle, "extract", path, *flags, "--iso", str(iso), "-o", own, "-q"], check=True)
        report = os.path.join(out, f"{name}-saddle.json")
        subprocess.run([saddle, "verify", path, *flags, "--iso", str(iso), own, "--json", report], capture_output=True)
        results["saddle"] = json.load(open(report))
        for tool, r in results.items():
            checks = {c["name"]: c for c in r["checks"]}
            failed = [c["name"] for c in r["checks"] if not c["passed"]]
            topo = checks.get("topology", {})
            part = checks.get("partition", {})
            rows.append((rel, iso, tool, r["input_triangles"], topo.get("failed", 0), topo.get("tested", 0),
                         part.get("failed", 0), ", ".join(failed) or "none"))
            print(rows[-1], flush=True)
    print("\n| volume | iso | mesh | triangles | cells with wrong topology | cells with wrong partition | failed checks |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r[0]} | {r[1]} | {r[2]} | {r[3]:,} | {r[4]:,} of {r[5]:,} | {r[6]:,} | {r[7]} |")


if __name__ == "__main__":
    main()
