#!/usr/bin/env python3
"""Writes the .vtp files in this folder with VTK's own vtkXMLPolyDataWriter (Debian:
python3-vtk9), one per DataArray encoding, so that the VTP reader is tested on bytes a real VTK
produced. Each holds the sphere of make_vtk_fixtures.py (34 points, 64 triangles) with its
point normals; test_mesh_export.cpp compares them with sphere_points.txt.
Run with the system python: /usr/bin/python3 make_vtp_fixtures.py
"""
import os

import vtk

from make_vtk_fixtures import HERE, sphere


def write(name, mode, encode=False, compress=True, header64=True):
    writer = vtk.vtkXMLPolyDataWriter()
    writer.SetFileName(os.path.join(HERE, name))
    writer.SetInputData(sphere())
    {"ascii": writer.SetDataModeToAscii, "binary": writer.SetDataModeToBinary,
     "appended": writer.SetDataModeToAppended}[mode]()
    writer.SetEncodeAppendedData(encode)
    if compress:
        writer.SetCompressorTypeToZLib()
    else:
        writer.SetCompressorTypeToNone()
    if header64:
        writer.SetHeaderTypeToUInt64()
    else:
        writer.SetHeaderTypeToUInt32()
    writer.Write()


def main():
    write("sphere_appended_raw_zlib.vtp", "appended")
    write("sphere_appended_base64.vtp", "appended", encode=True, compress=False, header64=False)
    write("sphere_binary_zlib32.vtp", "binary", header64=False)
    write("sphere_ascii.vtp", "ascii", compress=False)


if __name__ == "__main__":
    main()
