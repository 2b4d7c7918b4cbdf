#!/usr/bin/env python3
"""Writes the mesh reader fixtures in this folder (run from anywhere; the output is committed).

Each fixture imitates one writer or one variant of a format, built byte by byte with struct so
that the bytes are exactly what the format says, independent of saddle's own writers. The
reader tests (tests/io/test_mesh_read.cpp, test_mesh_errors.cpp) state what each one must give.
"""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))

# The unit cube: 8 corners, 6 quads (outward, counter-clockwise), i.e. 12 triangles.
CUBE_V = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 1), (1, 0, 1), (1, 1, 1), (0, 1, 1)]
CUBE_Q = [(0, 3, 2, 1), (4, 5, 6, 7), (0, 1, 5, 4), (1, 2, 6, 5), (2, 3, 7, 6), (3, 0, 4, 7)]
CUBE_T = [t for q in CUBE_Q for t in ((q[0], q[1], q[2]), (q[0], q[2], q[3]))]


def put(name, data):
    path = os.path.join(HERE, name)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "wb") as f:
        f.write(data.encode() if isinstance(data, str) else data)


def ply_header(fmt, elements, comments=()):
    lines = ["ply", f"format {fmt} 1.0"] + [f"comment {c}" for c in comments]
    for name, count, props in elements:
        lines.append(f"element {name} {count}")
        lines += [f"property {p}" for p in props]
    lines.append("end_header")
    return ("\n".join(lines) + "\n").encode()


# ---- PLY ------------------------------------------------------------------------------------

def ply_fixtures():
    # vtkPLYWriter (binary little-endian, float xyz, `list uchar int`, obj_info line).
    body = b"".join(struct.pack("<3f", *v) for v in CUBE_V)
    body += b"".join(struct.pack("<B3i", 3, *t) for t in CUBE_T)
    head = (b"ply\nformat binary_little_endian 1.0\ncomment VTK generated PLY File\n"
            b"obj_info vtkPolyData points and polygons: vtk4.0\nelement vertex 8\n"
            b"property float x\nproperty float y\nproperty float z\nelement face 12\n"
            b"property list uchar int vertex_indices\nend_header\n")
    put("ply/vtk_binary_le.ply", head + body)

    # Stanford-scan style: binary big-endian, double coordinates, quads, `list uchar int`.
    head = ply_header("binary_big_endian", [
        ("vertex", 8, ["double x", "double y", "double z"]),
        ("face", 6, ["list uchar int vertex_indices"])], ["big-endian doubles, quads"])
    body = b"".join(struct.pack(">3d", *v) for v in CUBE_V)
    body += b"".join(struct.pack(">B4i", 4, *q) for q in CUBE_Q)
    put("ply/big_endian_double_quads.ply", head + body)

    # meshio style: sized type names, float64, uint8/int32 list.
    head = ply_header("binary_little_endian", [
        ("vertex", 8, ["float64 x", "float64 y", "float64 z"]),
        ("face", 12, ["list uint8 int32 vertex_indices"])], ["Created by meshio"])
    body = b"".join(struct.pack("<3d", *v) for v in CUBE_V)
    body += b"".join(struct.pack("<B3i", 3, *t) for t in CUBE_T)
    put("ply/meshio_sized_types.ply", head + body)

    # MeshLab/Blender style clutter: colour before the coordinates, z before y, a vertex list
    # property, normals and value, a face flag after a ushort/uint index list, an edge element
    # and a material element after the faces.
    head = ply_header("binary_little_endian", [
        ("vertex", 8, ["uchar red", "uchar green", "uchar blue", "float x", "float z",
                       "list uchar float texcoord", "float y", "float nx", "float ny",
                       "float nz", "float value", "short flags"]),
        ("face", 6, ["list ushort uint vertex_indices", "int flags"]),
        ("edge", 2, ["int vertex1", "int vertex2"]),
        ("material", 1, ["uchar ambient_red", "float ambient_coeff"])],
        ["VCGLIB generated"])
    body = b""
    for i, (x, y, z) in enumerate(CUBE_V):
        body += struct.pack("<3B", 10, 20, 30) + struct.pack("<2f", x, z)
        body += struct.pack("<B", i % 3) + struct.pack(f"<{i % 3}f", *([0.5] * (i % 3)))
        body += struct.pack("<f", y) + struct.pack("<3f", x - 0.5, y - 0.5, z - 0.5)
        body += struct.pack("<f", i * 0.25) + struct.pack("<h", -1)
    body += b"".join(struct.pack("<H4I", 4, *q) + struct.pack("<i", 7) for q in CUBE_Q)
    body += struct.pack("<2i", 0, 1) + struct.pack("<2i", 1, 2)
    body += struct.pack("<Bf", 255, 0.5)
    put("ply/extras_normals_values.ply", head + body)

    # Old-style `vertex_index` name, char/short/uchar index types, signed counts.
    head = ply_header("binary_big_endian", [
        ("vertex", 4, ["short x", "short y", "short z"]),
        ("face", 2, ["list char short vertex_index"])])
    body = b"".join(struct.pack(">3h", *v) for v in [(0, 0, 0), (2, 0, 0), (2, 2, 0), (0, 2, 0)])
    body += struct.pack(">b3h", 3, 0, 1, 2) + struct.pack(">b3h", 3, 0, 2, 3)
    put("ply/vertex_index_short.ply", head + body)

    # ASCII with CRLF line ends, comments, obj_info, extra properties and a pentagon.
    text = ("ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nobj_info generated for tests\r\n"
            "element vertex 5\r\nproperty float confidence\r\nproperty float x\r\n"
            "property float y\r\nproperty float z\r\nproperty float intensity\r\n"
            "element face 1\r\nproperty list uchar int vertex_indices\r\nend_header\r\n"
            "1 0 0 0 0.5\r\n1 1 0 0 0.5\r\n1 1.5 1 0 0.5\r\n1 0.5 1.5 0 0.5\r\n"
            "1 -0.5 1 0 0.5\r\n5 0 1 2 3 4\r\n")
    put("ply/ascii_crlf_pentagon.ply", text)

    # ASCII, MeshLab style (trailing blanks), normals and values, float text in many shapes.
    text = ("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nproperty float nx\nproperty float ny\nproperty float nz\n"
            "property float value\nelement face 1\nproperty list uchar int vertex_indices\n"
            "end_header\n"
            "0 0 0 0 0 1 -1.5 \n1e0 0.0 +0 0 0 1 2.5e-3 \n0 1.0E0 -0 0 0 1 inf \n3 0 1 2 \n")
    put("ply/ascii_normals_values.ply", text)

    # Triangle strips (Cyberware style): -1 restarts a strip; the repeated 6 makes a
    # degenerate joining triangle.
    put("ply/tristrips.ply",
        ply_header("ascii", [("vertex", 7, ["float x", "float y", "float z"]),
                             ("tristrips", 1, ["list int int vertex_indices"])])
        + b"0 0 0\n1 0 0\n0 1 0\n1 1 0\n5 0 0\n6 0 0\n5 1 0\n"
        + b"9 0 1 2 3 -1 4 5 6 6\n")

    # A point cloud: vertices only.
    put("ply/points_only.ply", ply_header("ascii", [("vertex", 2, ["float x", "float y", "float z"])])
        + b"1 2 3\n4 5 6\n")


# ---- OBJ ------------------------------------------------------------------------------------

def obj_fixtures():
    lines = ["# cube, written with every corner form and relative indices", "mtllib cube.mtl",
             "o cube", "g side"]
    lines += [f"v {x} {y} {z}" for x, y, z in CUBE_V]
    lines += ["vt 0 0", "vt 1 0", "vt 1 1", "vn 0 0 1", "usemtl red", "s off"]
    # Quads in the forms a, a/b, a//c, a/b/c; the last three relative (negative).
    forms = ["{}", "{}/1", "{}//1", "{}/2/1"]
    for n, q in enumerate(CUBE_Q):
        if n < 3:
            idx = [i + 1 for i in q]
        else:
            idx = [i - 8 for i in q]  # relative to the 8 vertices defined so far
        lines.append("f " + " ".join(forms[(n + k) % 4].format(i) for k, i in enumerate(idx)))
    lines += ["l 1 2", "p 3", "# end"]
    put("obj/cube_corner_forms.obj", "\n".join(lines) + "\n")

    # MeshLab style: a normal per vertex, faces i//i, CRLF line ends, trailing comment.
    lines = ["# OBJ File Generated by Meshlab", "# Vertices: 3"]
    for (x, y, z), (a, b, c) in zip([(0, 0, 0), (1, 0, 0), (0, 1, 0)],
                                    [(0, 0, 1), (0, 0.6, 0.8), (0.6, 0, 0.8)]):
        lines += [f"vn {a} {b} {c}", f"v {x} {y} {z}"]
    lines += ["f 1//1 2//2 3//3 # the only face"]
    put("obj/meshlab_paired_normals.obj", "\r\n".join(lines) + "\r\n")

    # Normals indexed independently of positions: they cannot become per-vertex normals.
    put("obj/unpaired_normals.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n")

    # Colours after the coordinates (v x y z r g b), as some scanners write.
    put("obj/vertex_colours.obj", "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n")


# ---- STL ------------------------------------------------------------------------------------

def stl_binary(header, triangles, positions, count=None, pad=b""):
    data = header.ljust(80, b"\0")[:80]
    data += struct.pack("<I", len(triangles) if count is None else count)
    for t in triangles:
        data += struct.pack("<3f", 0, 0, 0)
        for i in t:
            data += struct.pack("<3f", *positions[i])
        data += struct.pack("<H", 0)
    return data + pad


def stl_fixtures():
    put("stl/binary_cube.stl", stl_binary(b"cube from make_fixtures.py", CUBE_T, CUBE_V))
    # Some CAD exporters start the binary header with "solid"; the size still says binary.
    put("stl/binary_solid_header.stl", stl_binary(b"solid cube (binary, honestly)", CUBE_T, CUBE_V))
    # Positions differing only in the sign of zero are bitwise different: not welded.
    put("stl/binary_signed_zero.stl",
        stl_binary(b"signed zero", [(0, 1, 2), (3, 2, 1)],
                   [(0.0, 0, 0), (1, 0, 0), (0, 1, 0), (-0.0, 0, 0)]))
    facets = []
    for t in [(0, 1, 2), (0, 2, 3)]:
        square = [(0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)]
        facets.append("  facet normal 0 0 1\n    outer loop\n" +
                      "".join(f"      vertex {x:e} {y:e} {z:e}\n" for x, y, z in (square[i] for i in t)) +
                      "    endloop\n  endfacet\n")
    put("stl/ascii_square.stl", "solid square\n" + "".join(facets) + "endsolid square\n")
    put("stl/ascii_upper_case.stl",
        "SOLID PART\r\nFACET NORMAL 0 0 1\r\nOUTER LOOP\r\nVERTEX 0 0 0\r\nVERTEX 1 0 0\r\n"
        "VERTEX 0 1 0\r\nENDLOOP\r\nENDFACET\r\nENDSOLID PART\r\n")


# ---- OFF ------------------------------------------------------------------------------------

def off_fixtures():
    lines = ["OFF", "# the unit cube, quads", "", "8 6 12  # vertices faces edges"]
    lines += [f"{x} {y} {z}" for x, y, z in CUBE_V]
    lines += ["# faces"] + ["4 " + " ".join(map(str, q)) for q in CUBE_Q]
    put("off/cube_comments.off", "\n".join(lines) + "\n")
    put("off/counts_on_keyword_line.off", "OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
    put("off/coff_colours.off",
        "COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2 1 0 0\n")
    put("off/noff_normals.off",
        "NOFF\n3 2 0\n0 0 0 0 0 1\n1 0 0 0 0 1\n0 1 0 0 0 1\n3 0 1 2\n2 0 1\n")
    put("off/no_keyword.off", "3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 2 1 0\n")


# ---- malformed inputs (each must give a clean Error(bad_input)) ------------------------------

def malformed_fixtures():
    cube_head = ply_header("binary_little_endian", [
        ("vertex", 8, ["float x", "float y", "float z"]),
        ("face", 12, ["list uchar int vertex_indices"])])
    verts = b"".join(struct.pack("<3f", *v) for v in CUBE_V)
    faces = b"".join(struct.pack("<B3i", 3, *t) for t in CUBE_T)
    put("malformed/ply_truncated_faces.ply", cube_head + verts + faces[:-5])
    put("malformed/ply_truncated_vertices.ply", cube_head + verts[:50])
    bad = bytearray(faces)
    struct.pack_into("<i", bad, 13 * 5 + 1 + 4, 99)  # face 5, second corner
    put("malformed/ply_index_out_of_range.ply", cube_head + verts + bytes(bad))
    bad = bytearray(faces)
    struct.pack_into("<i", bad, 13 * 2 + 1, -1)
    put("malformed/ply_negative_index.ply", cube_head + verts + bytes(bad))
    put("malformed/ply_huge_count.ply",
        ply_header("binary_little_endian", [("vertex", 4000000000000, ["float x", "float y", "float z"])])
        + verts)
    put("malformed/ply_no_end_header.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n")
    put("malformed/ply_unknown_type.ply",
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n1\n")
    put("malformed/ply_bad_format.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n")
    put("malformed/ply_no_format.ply", "ply\nelement vertex 0\nproperty float x\nend_header\n")
    put("malformed/ply_no_magic.ply", "PLY\nformat ascii 1.0\nend_header\n")
    put("malformed/ply_missing_z.ply",
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n")
    put("malformed/ply_no_vertex_indices.ply",
        "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uchar int corners\nend_header\n0 0 0\n0\n")
    put("malformed/ply_ascii_not_a_number.ply",
        "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
        "property float z\nend_header\n0 0 0\n1 zero 0\n")
    put("malformed/ply_ascii_truncated.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n3 0 1\n")
    put("malformed/ply_ascii_index_out_of_range.ply",
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
        "property float z\nelement face 2\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 3\n")
    put("malformed/ply_float_list_count.ply",
        "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
        "property float z\nelement face 0\nproperty list float int vertex_indices\nend_header\n")
    put("malformed/ply_bad_list_length.ply", cube_head + verts + b"\xff" + faces[1:])

    put("malformed/obj_index_zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n")
    put("malformed/obj_index_out_of_range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 4\n")
    put("malformed/obj_relative_too_far.obj", "v 0 0 0\nv 1 0 0\nf -1 -2 -3\n")
    put("malformed/obj_bad_vertex.obj", "v 0 0 0\nv 1 zero 0\n")
    put("malformed/obj_bad_index.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x/1\n")

    put("malformed/stl_truncated.stl", stl_binary(b"cut", CUBE_T, CUBE_V)[:-30])
    put("malformed/stl_too_short.stl", b"\x00" * 40)
    put("malformed/stl_huge_count.stl", stl_binary(b"lies", CUBE_T[:1], CUBE_V, count=0xFFFFFFFF))
    put("malformed/stl_ascii_bad_vertex.stl",
        "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0\nvertex 0 1 0\n"
        "endloop\nendfacet\nendsolid a\n")
    put("malformed/stl_ascii_two_vertices.stl",
        "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
        "endloop\nendfacet\nendsolid a\n")
    put("malformed/stl_ascii_unterminated.stl",
        "solid a\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n")
    put("malformed/stl_ascii_unknown_keyword.stl", "solid a\nfacet normal 0 0 1\nvertices 0 0 0\n")

    put("malformed/off_bad_keyword.off", "MESH\n3 1 0\n")
    put("malformed/off_huge_count.off", "OFF\n999999999999 1 0\n0 0 0\n")
    put("malformed/off_truncated.off", "OFF\n3 1 0\n0.000 0.000 0.000\n1.000 0.000 0.000\n")
    put("malformed/off_index_out_of_range.off", "OFF\n3 2 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 7\n")
    put("malformed/off_short_face.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n4 0 1 2\n")
    put("malformed/off_bad_number.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 one 0\n3 0 1 2\n")
    put("malformed/off_binary.off", "OFF BINARY\n")
    put("malformed/off_4d.off", "4OFF\n1 0 0\n0 0 0 1\n")

    put("malformed/unknown_format.mesh", "this is not a mesh\n")
    put("malformed/empty.ply", b"")


if __name__ == "__main__":
    ply_fixtures()
    obj_fixtures()
    stl_fixtures()
    off_fixtures()
    malformed_fixtures()
