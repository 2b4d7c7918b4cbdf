#!/usr/bin/env python3
"""Writes the files in this folder with VTK's own writers (Debian: python3-vtk9), so that the
reader tests load bytes a real VTK produced, not our idea of them.

All files hold the same vtkSphereSource sphere (theta 8, phi 6: 34 points, 64 triangles);
test_mesh_read.cpp checks that every one reads back to those counts and coordinates.
Run with the system python: /usr/bin/python3 make_vtk_fixtures.py
"""
import os

import vtk

HERE = os.path.dirname(os.path.abspath(__file__))


def sphere():
    source = vtk.vtkSphereSource()
    source.SetThetaResolution(8)
    source.SetPhiResolution(6)
    source.SetRadius(1.25)
    source.SetCenter(0.5, -2.0, 3.0)
    source.Update()
    return source.GetOutput()


def write(writer, name, data, **settings):
    writer.SetFileName(os.path.join(HERE, name))
    writer.SetInputData(data)
    for key, value in settings.items():
        getattr(writer, key)(*value) if isinstance(value, tuple) else getattr(writer, key)()
    writer.Write()


def main():
    data = sphere()
    write(vtk.vtkPLYWriter(), "sphere_binary_le.ply", data,
          SetFileTypeToBinary=(), SetDataByteOrderToLittleEndian=())
    write(vtk.vtkPLYWriter(), "sphere_binary_be.ply", data,
          SetFileTypeToBinary=(), SetDataByteOrderToBigEndian=())
    write(vtk.vtkPLYWriter(), "sphere_ascii.ply", data, SetFileTypeToASCII=())
    write(vtk.vtkSTLWriter(), "sphere_binary.stl", data, SetFileTypeToBinary=())
    write(vtk.vtkSTLWriter(), "sphere_ascii.stl", data, SetFileTypeToASCII=())
    write(vtk.vtkOBJWriter(), "sphere.obj", data)
    # The coordinates as VTK holds them (float32), for the tests to compare against.
    points = data.GetPoints()
    with open(os.path.join(HERE, "sphere_points.txt"), "w") as f:
        for i in range(points.GetNumberOfPoints()):
            f.write("%r %r %r\n" % points.GetPoint(i))


if __name__ == "__main__":
    main()
