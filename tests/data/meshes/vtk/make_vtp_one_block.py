#!/usr/bin/env python3
"""Writes one_block_be.vtp: a VTP whose every array is a single vtkZLibDataCompressor block
(header_type UInt32, byte_order BigEndian, raw appended data), as VTK writes with a block size
larger than the arrays. It holds a 60 x 100 grid of quads (Float64 points, Int32 offsets, Int64
connectivity, one quad in five as a triangle pair) — more than 64 KiB inflated per array, so
that a reader inflating a piece at a time crosses pieces inside one block.
Run with the system python: /usr/bin/python3 make_vtp_one_block.py
"""
import os
import struct
import zlib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))


def main():
    nx, ny = 60, 100
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    points = np.stack([i * 0.25, j * 0.5, np.sin(i * 0.3) * np.cos(j * 0.2)], axis=-1).reshape(-1, 3)
    cells = []
    for a in range(nx - 1):
        for b in range(ny - 1):
            p = [a * ny + b, (a + 1) * ny + b, (a + 1) * ny + b + 1, a * ny + b + 1]
            if (a + b) % 5 == 0:
                cells += [p[:3], [p[0], p[2], p[3]]]
            else:
                cells.append(p)
    connectivity = np.array([c for cell in cells for c in cell], dtype=">i8")
    offsets = np.cumsum([len(c) for c in cells]).astype(">i4")
    arrays = [points.astype(">f8").tobytes(), connectivity.tobytes(), offsets.tobytes()]
    blobs, at = [], 0
    xml_offsets = []
    for raw in arrays:
        packed = zlib.compress(raw, 6)
        blob = struct.pack(">IIII", 1, len(raw), len(raw), len(packed)) + packed
        xml_offsets.append(at)
        blobs.append(blob)
        at += len(blob)
    xml = f"""<?xml version="1.0"?>
<VTKFile type="PolyData" version="1.0" byte_order="BigEndian" header_type="UInt32" compressor="vtkZLibDataCompressor">
  <PolyData>
    <Piece NumberOfPoints="{len(points)}" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="{len(cells)}">
      <Points>
        <DataArray type="Float64" Name="Points" NumberOfComponents="3" format="appended" offset="{xml_offsets[0]}"/>
      </Points>
      <Polys>
        <DataArray type="Int64" Name="connectivity" format="appended" offset="{xml_offsets[1]}"/>
        <DataArray type="Int32" Name="offsets" format="appended" offset="{xml_offsets[2]}"/>
      </Polys>
    </Piece>
  </PolyData>
  <AppendedData encoding="raw">
   _"""
    with open(os.path.join(HERE, "one_block_be.vtp"), "wb") as f:
        f.write(xml.encode() + b"".join(blobs) + b"\n  </AppendedData>\n</VTKFile>\n")


if __name__ == "__main__":
    main()
