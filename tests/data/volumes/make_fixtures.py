#!/usr/bin/env python3
"""Writes the small volume fixtures under tests/data/volumes/ (run from anywhere; the files are
committed, this script documents how each was made and regenerates them byte for byte).

Valid fixtures hold the "ramp": a 3 x 2 x 2 grid whose sample i (x fastest) has the value
ramp(type, i) below, mirrored by rampValue() in tests/io/test_volume_support.hpp. Malformed
fixtures each break one thing a reader must reject with a clear saddle::Error.
"""
import base64
import gzip
import math
import struct
import zlib
from pathlib import Path

ROOT = Path(__file__).resolve().parent
DIMS = (3, 2, 2)
N = 12
CODE = {"uint8": "B", "int8": "b", "uint16": "H", "int16": "h", "uint32": "I", "int32": "i",
        "float32": "f", "float64": "d"}


def ramp(typ, i):
    return {
        "uint8": i * 20,
        "int8": i * 10 - 60,
        "uint16": i * 5000,
        "int16": i * 1000 - 5000,
        "uint32": i * 300000000,
        "int32": i * 100000000 - 500000000,
        "float32": (i - 5) * 0.25,
        "float64": (i - 5) * 0.125,
    }[typ]


def values(typ):
    return [ramp(typ, i) for i in range(N)]


def pack(typ, endian="<", vals=None):
    vals = values(typ) if vals is None else vals
    return struct.pack(endian + str(len(vals)) + CODE[typ], *vals)


def text_values(typ):
    return " ".join(repr(v) if isinstance(v, float) else str(v) for v in values(typ))


def gz(data):
    return gzip.compress(data, compresslevel=9, mtime=0)


def write(rel, data):
    path = ROOT / rel
    path.parent.mkdir(parents=True, exist_ok=True)
    if isinstance(data, str):
        data = data.encode("latin-1")
    path.write_bytes(data)


# ------------------------------------------------------------------------------------- raw
def raw_fixtures():
    for typ in CODE:
        write(f"raw/ramp_{typ}_le.raw", pack(typ))
    write("raw/ramp_int16_be.raw", pack("int16", ">"))
    write("raw/ramp_float32_skip16.raw", b"\xff" * 16 + pack("float32"))
    write("raw/ramp_uint8_trailing.raw", pack("uint8") + b"\x00\x00\x00")
    write("raw/short.raw", b"\x01\x02\x03\x04\x05")
    write("raw/unknown.volume", "just some text that is no volume header at all\n")


# ------------------------------------------------------------------------------------ NRRD
def nrrd(fields, data=b"", magic="NRRD0004"):
    return (magic + "\n" + "".join(f + "\n" for f in fields) + "\n").encode("latin-1") + data


BASE = ["dimension: 3", "sizes: 3 2 2"]


def nrrd_fixtures():
    u8 = pack("uint8")
    write("nrrd/ramp_gzip.nrrd", nrrd(["type: short", *BASE, "endian: little", "encoding: gzip",
                                       "spacings: 0.5 1.5 2.5"], gz(pack("int16"))))
    write("nrrd/ramp_ascii.nrrd", nrrd(["type: float", *BASE, "encoding: ascii"],
                                       (text_values("float32") + "\n").encode()))
    hexed = pack("uint16", ">").hex()
    write("nrrd/ramp_hex.nrrd", nrrd(["type: unsigned short", *BASE, "endian: big", "encoding: hex"],
                                     (hexed[:20] + "\n" + hexed[20:].upper() + "\n").encode()))
    write("nrrd/ramp_big.nrrd", nrrd(["type: int32", *BASE, "endian: big", "encoding: raw",
                                      "# a comment line", "key:=value pairs are not fields"],
                                     pack("int32", ">")))
    write("nrrd/directions_negative.nrrd",
          nrrd(["type: uchar", *BASE, "encoding: raw", "space: right-anterior-superior",
                "space directions: (-2,0,0) (0, 3, 0) (0,0,-4)", "space origin: (1,2,3)",
                "kinds: domain domain domain"], u8))
    c, s = math.cos(math.pi / 4), math.sin(math.pi / 4)
    write("nrrd/directions_oblique.nrrd",
          nrrd(["type: uchar", *BASE, "encoding: raw", "space dimension: 3",
                f"space directions: ({2 * c!r},{2 * s!r},0) ({-s!r},{c!r},0) (0,0,1)",
                "space origin: (0,0,0)"], u8))
    write("nrrd/axis_mins.nrrd", nrrd(["type: uchar", *BASE, "encoding: raw", "spacings: 2 2 2",
                                       "axis mins: 10 20 30", "centers: cell cell cell"], u8))
    write("nrrd/old_spellings.nrrd", nrrd(["type: uchar", *BASE, "encoding: raw", "datafile: ./ramp_uint8.bin"],
                                          magic="NRRD0001"))
    write("nrrd/ramp_uint8.bin", u8)
    # Detached, one slice per file listed by name.
    write("nrrd/list.nhdr", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 3 2 2\nencoding: raw\n"
                            "data file: LIST 2\nlist_a.raw\nlist_b.raw\n")
    write("nrrd/list_a.raw", u8[:6])
    write("nrrd/list_b.raw", u8[6:])
    write("nrrd/pattern.nhdr", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 3 2 2\nencoding: raw\n"
                               "data file: slice%03d.raw 2 1 -1\n")
    write("nrrd/slice002.raw", u8[:6])
    write("nrrd/slice001.raw", u8[6:])
    write("nrrd/byteskip_end.nhdr", "NRRD0004\ntype: int16\ndimension: 3\nsizes: 3 2 2\nendian: little\n"
                                    "encoding: raw\nbyte skip: -1\ndata file: byteskip_end.raw\n")
    write("nrrd/byteskip_end.raw", b"JUNKJUNKJUNK" + pack("int16"))
    write("nrrd/lineskip.nhdr", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 3 2 2\nencoding: raw\n"
                                "line skip: 2\nbyte skip: 3\ndata file: lineskip.dat\n")
    write("nrrd/lineskip.dat", b"first line\nsecond line\nxyz" + u8)
    write("nrrd/gzip_byteskip.nhdr", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 3 2 2\nencoding: gzip\n"
                                     "byte skip: 4\ndata file: gzip_byteskip.raw.gz\n")
    write("nrrd/gzip_byteskip.raw.gz", gz(b"SKIP" + u8))

    # ---- malformed
    ok = ["type: uchar", *BASE, "encoding: raw"]
    write("nrrd/not_nrrd.nrrd", "NRRX0004\ntype: uchar\n\n")
    write("nrrd/no_type.nrrd", nrrd([*BASE, "encoding: raw"], u8))
    write("nrrd/bad_type.nrrd", nrrd(["type: quaternion", *BASE, "encoding: raw"], u8))
    write("nrrd/int64.nrrd", nrrd(["type: int64", *BASE, "endian: little", "encoding: raw"], u8 * 8))
    write("nrrd/bad_encoding.nrrd", nrrd(["type: uchar", *BASE, "encoding: zip"], u8))
    write("nrrd/bzip2.nrrd", nrrd(["type: uchar", *BASE, "encoding: bzip2"], u8))
    write("nrrd/dim2.nrrd", nrrd(["type: uchar", "dimension: 2", "sizes: 6 2", "encoding: raw"], u8))
    write("nrrd/sizes_count.nrrd", nrrd(["type: uchar", "dimension: 3", "sizes: 3 2", "encoding: raw"], u8))
    write("nrrd/sizes_bad.nrrd", nrrd(["type: uchar", "dimension: 3", "sizes: 3 x 2", "encoding: raw"], u8))
    write("nrrd/size_one.nrrd", nrrd(["type: uchar", "dimension: 3", "sizes: 6 2 1", "encoding: raw"], u8))
    write("nrrd/overflow.nrrd", nrrd(["type: double", "dimension: 3",
                                      "sizes: 4294967296 4294967296 4294967296", "endian: little",
                                      "encoding: raw"], u8))
    write("nrrd/absurd.nrrd", nrrd(["type: uchar", "dimension: 3", "sizes: 100000 100000 100000",
                                    "encoding: raw"], u8))
    write("nrrd/absurd_gzip.nrrd", nrrd(["type: uchar", "dimension: 3", "sizes: 100000 100000 100000",
                                         "encoding: gzip"], gz(u8)))
    write("nrrd/truncated.nrrd", nrrd(ok, u8[:5]))
    packed = gz(pack("int16") * 50)
    write("nrrd/truncated_gzip.nrrd", nrrd(["type: short", "dimension: 3", "sizes: 30 10 2",
                                            "endian: little", "encoding: gzip"], packed[: len(packed) // 2]))
    bad = bytearray(gz(bytes(range(256)) * 8))
    for k in range(20, 40):
        bad[k] ^= 0x5A
    write("nrrd/corrupt_gzip.nrrd", nrrd(["type: uchar", "dimension: 3", "sizes: 16 16 8",
                                          "encoding: gzip"], bytes(bad)))
    write("nrrd/missing_datafile.nhdr", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 3 2 2\nencoding: raw\n"
                                        "data file: nothere.raw\n")
    write("nrrd/duplicate.nrrd", nrrd(["type: uchar", *BASE, "encoding: raw", "type: short"], u8))
    write("nrrd/no_endian.nrrd", nrrd(["type: short", *BASE, "encoding: raw"], pack("int16")))
    write("nrrd/bad_endian.nrrd", nrrd(["type: short", *BASE, "endian: middle", "encoding: raw"], pack("int16")))
    write("nrrd/both_spacing.nrrd", nrrd([*ok, "spacings: 1 1 1", "space: RAS",
                                          "space directions: (1,0,0) (0,1,0) (0,0,1)"], u8))
    write("nrrd/bad_spacing.nrrd", nrrd([*ok, "spacings: 1 abc 1"], u8))
    write("nrrd/nan_spacings.nrrd", nrrd([*ok, "spacings: nan nan nan"], u8))
    write("nrrd/zero_spacing.nrrd", nrrd([*ok, "spacings: 1 0 1"], u8))
    write("nrrd/none_direction.nrrd", nrrd([*ok, "space: RAS", "space directions: none (1,0,0) (0,1,0)"], u8))
    write("nrrd/bad_vector.nrrd", nrrd([*ok, "space: RAS", "space origin: (1,2)"], u8))
    write("nrrd/zero_direction.nrrd", nrrd([*ok, "space: RAS", "space directions: (0,0,0) (0,1,0) (0,0,1)"], u8))
    write("nrrd/space_time.nrrd", nrrd([*ok, "space: RAST"], u8))
    write("nrrd/pattern_bad.nhdr", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 3 2 2\nencoding: raw\n"
                                   "data file: slice%s 1 2 1\n")
    write("nrrd/pattern_missing.nhdr", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 3 2 2\nencoding: raw\n"
                                       "data file: slice%03d.raw 1 4 1\n")
    write("nrrd/pattern_step.nhdr", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 3 2 2\nencoding: raw\n"
                                    "data file: slice%03d.raw 1 2 0\n")
    write("nrrd/list_count.nhdr", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 3 2 2\nencoding: raw\n"
                                  "data file: LIST 2\nlist_a.raw\nlist_b.raw\nlist_a.raw\n")
    write("nrrd/byteskip_past.nhdr", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 3 2 2\nencoding: raw\n"
                                     "byte skip: 1000\ndata file: ramp_uint8.bin\n")
    write("nrrd/lineskip_past.nhdr", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 3 2 2\nencoding: raw\n"
                                     "line skip: 5\ndata file: lineskip.dat\n")
    write("nrrd/ascii_bad.nrrd", nrrd(["type: float", *BASE, "encoding: ascii"], b"0 1 2 3 abc 5 6 7 8 9 10 11\n"))
    write("nrrd/ascii_range.nrrd", nrrd(["type: uchar", *BASE, "encoding: ascii"], b"0 1 2 300 4 5 6 7 8 9 10 11\n"))
    write("nrrd/ascii_capacity.nrrd", nrrd(["type: uchar", *BASE, "encoding: ascii"], b"0 1 2 3 4 5 6 7 8 9\n"))
    write("nrrd/ascii_short.nrrd", nrrd(["type: float", *BASE, "encoding: ascii"],
                                        b"0.000 1.000 2.000 3.000 4.000 5.000 6.000 7.000 8.000 9.000\n"))
    write("nrrd/no_blank_line.nrrd", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 3 2 2\nencoding: raw\n")
    write("nrrd/kinds_rgb.nrrd", nrrd([*ok, "kinds: RGB-color domain domain"], u8))
    write("nrrd/bad_line.nrrd", nrrd([*ok, "this line has no colon"], u8))
    write("nrrd/byteskip_gzip_end.nrrd", nrrd(["type: uchar", *BASE, "encoding: gzip", "byte skip: -1"], gz(u8)))
    write("nrrd/hex_bad.nrrd", nrrd(["type: uchar", *BASE, "encoding: hex"], b"00010203zz05060708090a0b\n"))


# ------------------------------------------------------------------------------- MetaImage
def mha(lines, data=b""):
    return ("".join(line + "\n" for line in lines)).encode("latin-1") + data


META = ["ObjectType = Image", "NDims = 3", "DimSize = 3 2 2"]


def metaimage_fixtures():
    u8 = pack("uint8")
    write("metaimage/ramp_local.mha", mha([*META, "ElementSpacing = 0.5 1 2", "Offset = -1 -2 -3",
                                           "BinaryDataByteOrderMSB = False", "ElementType = MET_SHORT",
                                           "ElementDataFile = LOCAL"], pack("int16")))
    write("metaimage/ramp_msb.mha", mha([*META, "ElementByteOrderMSB = True", "ElementType = MET_USHORT",
                                         "ElementDataFile = LOCAL"], pack("uint16", ">")))
    write("metaimage/ramp_zlib.mha", mha([*META, "CompressedData = True", "ElementType = MET_FLOAT",
                                          "ElementDataFile = LOCAL"], zlib.compress(pack("float32"), 9)))
    write("metaimage/ramp_ascii.mha", mha([*META, "BinaryData = False", "ElementType = MET_DOUBLE",
                                           "ElementDataFile = LOCAL"], (text_values("float64") + "\n").encode()))
    write("metaimage/headersize.mhd", mha([*META, "HeaderSize = 10", "ElementType = MET_UCHAR",
                                           "ElementDataFile = headersize.raw"]))
    write("metaimage/headersize.raw", b"0123456789" + u8)
    write("metaimage/headersize_end.mhd", mha([*META, "HeaderSize = -1", "ElementType = MET_CHAR",
                                               "ElementDataFile = headersize_end.raw"]))
    write("metaimage/headersize_end.raw", b"a header of unknown length" + pack("int8"))
    write("metaimage/list.mhd", mha([*META, "ElementType = MET_UCHAR", "ElementDataFile = LIST 2D",
                                     "list_0.raw", "list_1.raw"]))
    write("metaimage/list_0.raw", u8[:6])
    write("metaimage/list_1.raw", u8[6:])
    write("metaimage/pattern.mhd", mha([*META, "ElementType = MET_UCHAR", "ElementDataFile = pat_%d.raw 1 2 1"]))
    write("metaimage/pat_1.raw", u8[:6])
    write("metaimage/pat_2.raw", u8[6:])
    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)
    write("metaimage/oblique.mha", mha([*META, f"TransformMatrix = {c!r} {s!r} 0 {-s!r} {c!r} 0 0 0 1",
                                        "ElementSpacing = 2 2 2", "ElementType = MET_UCHAR",
                                        "ElementDataFile = LOCAL"], u8))
    write("metaimage/elementsize.mha", mha([*META, "ElementSize = 3 4 5", "ElementType = MET_UCHAR",
                                            "ElementDataFile = LOCAL"], u8))
    write("metaimage/uint32.mha", mha([*META, "ElementType = MET_UINT", "ElementDataFile = LOCAL"], pack("uint32")))

    ok_tail = ["ElementType = MET_UCHAR", "ElementDataFile = LOCAL"]
    write("metaimage/no_ndims.mha", mha(["ObjectType = Image", "DimSize = 3 2 2", *ok_tail], u8))
    write("metaimage/ndims2.mha", mha(["ObjectType = Image", "NDims = 2", "DimSize = 6 2", *ok_tail], u8))
    write("metaimage/bad_dimsize.mha", mha(["NDims = 3", "DimSize = 3 2", *ok_tail], u8))
    write("metaimage/element_type_bad.mha", mha([*META, "ElementType = MET_FOO", "ElementDataFile = LOCAL"], u8))
    write("metaimage/long_long.mha", mha([*META, "ElementType = MET_LONG_LONG", "ElementDataFile = LOCAL"], u8 * 8))
    write("metaimage/array.mha", mha([*META, "ElementType = MET_UCHAR_ARRAY", "ElementDataFile = LOCAL"], u8))
    write("metaimage/channels.mha", mha([*META, "ElementNumberOfChannels = 3", *ok_tail], u8 * 3))
    write("metaimage/no_datafile.mha", mha([*META, "ElementType = MET_UCHAR"]))
    write("metaimage/missing_file.mhd", mha([*META, "ElementType = MET_UCHAR", "ElementDataFile = absent.raw"]))
    write("metaimage/truncated.mha", mha([*META, *ok_tail], u8[:7]))
    bad = bytearray(zlib.compress(bytes(range(256)) * 8, 9))
    for k in range(10, 30):
        bad[k] ^= 0x33
    write("metaimage/corrupt_zlib.mha", mha(["NDims = 3", "DimSize = 16 16 8", "CompressedData = True",
                                             *ok_tail], bytes(bad)))
    write("metaimage/contradict_msb.mha", mha([*META, "BinaryDataByteOrderMSB = True", "ElementByteOrderMSB = False",
                                               *ok_tail], u8))
    write("metaimage/contradict_origin.mha", mha([*META, "Offset = 0 0 0", "Origin = 1 0 0", *ok_tail], u8))
    write("metaimage/bad_bool.mha", mha([*META, "BinaryData = Maybe", *ok_tail], u8))
    write("metaimage/bad_spacing.mha", mha([*META, "ElementSpacing = 1 nan 1", *ok_tail], u8))
    write("metaimage/headersize_past.mhd", mha([*META, "HeaderSize = 5000", "ElementType = MET_UCHAR",
                                                "ElementDataFile = headersize.raw"]))
    write("metaimage/objecttype.mha", mha(["ObjectType = Mesh", "NDims = 3", "DimSize = 3 2 2", *ok_tail], u8))
    write("metaimage/absurd.mha", mha(["NDims = 3", "DimSize = 100000 100000 100000", *ok_tail], u8))
    write("metaimage/overflow.mha", mha(["NDims = 3", "DimSize = 4294967296 4294967296 4294967296",
                                         "ElementType = MET_DOUBLE", "ElementDataFile = LOCAL"], u8))
    write("metaimage/no_equals.mha", mha([*META, "ElementType MET_UCHAR", "ElementDataFile = LOCAL"], u8))


# -------------------------------------------------------------------------------- VTK legacy
def vtk_fixtures():
    head = "# vtk DataFile Version 3.0\nramp fixture\n"
    ascii_ramp = " ".join(str(v) for v in values("int16"))
    write("vtk/ramp_ascii.vtk",
          head + "ASCII\nDATASET STRUCTURED_POINTS\nFIELD FieldData 1\ntime 1 1 double\n0.5\n"
          "DIMENSIONS 3 2 2\nSPACING 0.5 1 2\nORIGIN 10 20 30\n"
          "CELL_DATA 2\nSCALARS cellvalues float 1\nLOOKUP_TABLE default\n1.5 2.5\n"
          "POINT_DATA 12\nVECTORS flow float\n" + " ".join(["0 0 1"] * 12) + "\n"
          "SCALARS ramp short 1\n" + ascii_ramp + "\n")
    body = (head + "BINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 3 2 2\nASPECT_RATIO 1 1 1\nORIGIN 0 0 0\n"
            "POINT_DATA 12\nCOLOR_SCALARS rgb 3\n").encode() + bytes(36) + b"\n"
    body += b"TEXTURE_COORDINATES tc 2 float\n" + bytes(12 * 2 * 4) + b"\n"
    body += b"SCALARS ramp short\nLOOKUP_TABLE default\n" + pack("int16", ">") + b"\n"
    body += b"VECTORS never_read float\n" + bytes(10)  # after the scalars: not parsed
    write("vtk/ramp_binary.vtk", body)
    write("vtk/ramp_multicomp.vtk",
          head + "ASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 3 2 2\nSPACING 1 1 1\nORIGIN 0 0 0\n"
          "POINT_DATA 12\nSCALARS rgb unsigned_char 3\nLOOKUP_TABLE default\n" + " ".join(["1 2 3"] * 12) + "\n"
          "METADATA\nINFORMATION 0\n\n"
          "SCALARS density double\nLOOKUP_TABLE default\n" + text_values("float64") + "\n")
    write("vtk/ramp_v5.vtk",
          "# vtk DataFile Version 5.1\nv5\nBINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 3 2 2\n"
          "SPACING 1 1 1\nORIGIN 0 0 0\nPOINT_DATA 12\nFIELD FieldData 2\n".encode()
          + b"a 1 12 unsigned_char\n" + bytes(12) + b"\nMETADATA\nINFORMATION 1\nNAME L LOCATION k\nDATA 0\n\n"
          + b"b 1 2 int\n" + bytes(8) + b"\n"
          + b"SCALARS s unsigned_char 1\nLOOKUP_TABLE default\n" + pack("uint8") + b"\n")

    pre = head + "ASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 3 2 2\nSPACING 1 1 1\nORIGIN 0 0 0\n"
    twelve = " ".join(str(i) for i in range(12)) + "\n"
    write("vtk/not_vtk.vtk", "# just a comment\nnothing\n")
    write("vtk/version9.vtk", "# vtk DataFile Version 9.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n")
    write("vtk/polydata.vtk", head + "ASCII\nDATASET POLYDATA\nPOINTS 1 float\n0 0 0\n")
    write("vtk/no_dims.vtk", head + "ASCII\nDATASET STRUCTURED_POINTS\nPOINT_DATA 12\n")
    write("vtk/point_mismatch.vtk", pre + "POINT_DATA 10\nSCALARS s float\n" + twelve)
    write("vtk/no_scalars.vtk", pre + "POINT_DATA 12\nVECTORS v float\n" + " ".join(["0 0 1"] * 12) + "\n")
    write("vtk/multicomp_only.vtk", pre + "POINT_DATA 12\nSCALARS rgb float 3\n" + " ".join(["1 2 3"] * 12) + "\n")
    write("vtk/bad_type.vtk", pre + "POINT_DATA 12\nSCALARS s complex\n" + twelve)
    write("vtk/long_type.vtk", pre + "POINT_DATA 12\nSCALARS s vtktypeint64\n" + twelve)
    write("vtk/truncated_binary.vtk", (head + "BINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 3 2 2\n"
                                       "SPACING 1 1 1\nORIGIN 0 0 0\nPOINT_DATA 12\nSCALARS s float\n"
                                       "LOOKUP_TABLE default\n").encode() + bytes(20))
    write("vtk/ascii_bad.vtk", pre + "POINT_DATA 12\nSCALARS s float\n0 1 2 3 4 5 6 7 x 9 10 11\n")
    write("vtk/bad_mode.vtk", head + "TEXT\nDATASET STRUCTURED_POINTS\n")
    write("vtk/unknown_keyword.vtk", pre + "POINT_DATA 12\nWIBBLE 3\n")
    write("vtk/dims_one.vtk", head + "ASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 6 2 1\n")
    write("vtk/bad_spacing.vtk", head + "ASCII\nDATASET STRUCTURED_POINTS\nDIMENSIONS 3 2 2\nSPACING 1 0 1\n")
    write("vtk/duplicate_origin.vtk", pre + "ORIGIN 1 0 0\nPOINT_DATA 12\nSCALARS s float\n" + twelve)
    write("vtk/absurd.vtk", (head + "BINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 100000 100000 100000\n"
                             "POINT_DATA 1000000000000000\nSCALARS s unsigned_char\nLOOKUP_TABLE default\n").encode()
          + bytes(12))
    write("vtk/vectors_truncated.vtk", (head + "BINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 3 2 2\n"
                                        "POINT_DATA 12\nVECTORS v double\n").encode() + bytes(100))


# ------------------------------------------------------------------------------------ VTI
def vti(body, *, header_type="UInt32", compressor=None, byte_order="LittleEndian", vtype="ImageData",
        extent="0 2 0 1 0 1", image_attrs='Origin="0 0 0" Spacing="1 1 1"', appended=b""):
    comp = f' compressor="{compressor}"' if compressor else ""
    text = (f'<?xml version="1.0"?>\n<VTKFile type="{vtype}" version="1.0" byte_order="{byte_order}" '
            f'header_type="{header_type}"{comp}>\n'
            f'  <ImageData WholeExtent="{extent}" {image_attrs}>\n'
            f'  <Piece Extent="{extent}">\n{body}  </Piece>\n  </ImageData>\n')
    data = text.encode()
    if appended:
        data += appended
    data += b"</VTKFile>\n"
    return data


def header_ints(values_, header_type, endian="<"):
    return struct.pack(endian + str(len(values_)) + ("I" if header_type == "UInt32" else "Q"), *values_)


def zlib_blocks(raw, block, header_type, endian="<"):
    chunks = [raw[i:i + block] for i in range(0, len(raw), block)]
    packed = [zlib.compress(c, 9) for c in chunks]
    last = len(chunks[-1]) if len(chunks[-1]) != block else 0
    head = header_ints([len(chunks), block, last] + [len(p) for p in packed], header_type, endian)
    return head, b"".join(packed)


def vti_fixtures():
    text = " ".join(str(v) for v in values("int16"))
    write("vti/ramp_ascii.vti", vti(f'    <PointData Scalars="ramp">\n      <DataArray type="Int16" Name="ramp" '
                                    f'format="ascii">\n        {text}\n      </DataArray>\n    </PointData>\n'))
    raw = pack("float32")
    b64 = base64.b64encode(header_ints([len(raw)], "UInt32") + raw).decode()
    write("vti/ramp_binary.vti", vti(f'    <PointData>\n      <DataArray type="Float32" Name="ramp" '
                                     f'format="binary">\n        {b64}\n      </DataArray>\n    </PointData>\n',
                                     image_attrs='Origin="1 2 3" Spacing="0.5 0.25 2"'))
    # Appended raw, UInt64 headers, zlib: a 3-component array first, then the named scalars.
    vec_head, vec_packed = zlib_blocks(bytes(12 * 3 * 4), 64, "UInt64")
    ramp_head, ramp_packed = zlib_blocks(pack("float64"), 40, "UInt64")
    first = vec_head + vec_packed
    appended = b'  <AppendedData encoding="raw">\n   _' + first + ramp_head + ramp_packed + b"\n  </AppendedData>\n"
    write("vti/ramp_appended_raw.vti",
          vti(f'    <PointData Scalars="density" Vectors="flow">\n'
              f'      <DataArray type="Float32" Name="flow" NumberOfComponents="3" format="appended" offset="0"/>\n'
              f'      <DataArray type="Float64" Name="density" format="appended" offset="{len(first)}"/>\n'
              f'    </PointData>\n', header_type="UInt64", compressor="vtkZLibDataCompressor", appended=appended))
    raw = pack("int32")
    other = base64.b64encode(header_ints([4], "UInt32") + b"\x00\x00\x80\x3f").decode()
    mine = base64.b64encode(header_ints([len(raw)], "UInt32") + raw).decode()
    appended = f'  <AppendedData encoding="base64">\n   _{other}{mine}\n  </AppendedData>\n'.encode()
    write("vti/ramp_appended_base64.vti",
          vti(f'    <PointData>\n      <DataArray type="Int32" Name="ramp" format="appended" '
              f'offset="{len(other)}"/>\n    </PointData>\n'
              f'    <CellData>\n      <DataArray type="Float32" Name="c" format="appended" offset="0"/>\n'
              f'    </CellData>\n', appended=appended))
    head, packed = zlib_blocks(pack("uint16", ">"), 10, "UInt32", ">")
    b64 = base64.b64encode(head).decode() + base64.b64encode(packed).decode()
    write("vti/ramp_bigendian.vti",
          vti(f'    <PointData Scalars="ramp">\n      <DataArray type="UInt16" Name="ramp" format="binary">\n'
              f'        {b64}\n      </DataArray>\n    </PointData>\n', byte_order="BigEndian",
              compressor="vtkZLibDataCompressor"))
    text8 = " ".join(str(v) for v in values("uint8"))
    write("vti/ramp_extent.vti",
          vti(f'    <PointData><DataArray type="UInt8" Name="u" format="ascii">{text8}</DataArray></PointData>\n',
              extent="2 4 0 1 5 6", image_attrs='Origin="1 1 1" Spacing="2 2 2"'))
    write("vti/direction.vti",
          vti(f'    <PointData><DataArray type="UInt8" Name="u" format="ascii">{text8}</DataArray></PointData>\n',
              image_attrs='Origin="0 0 0" Spacing="1 1 1" Direction="0 -1 0 1 0 0 0 0 1"'))

    simple = f'    <PointData><DataArray type="UInt8" Name="u" format="ascii">{text8}</DataArray></PointData>\n'
    write("vti/not_imagedata.vti", vti(simple, vtype="PolyData"))
    write("vti/bad_xml.vti", b'<?xml version="1.0"?>\n<VTKFile type="ImageData"><ImageData WholeExtent="0 2 0 1 0 1">'
                             b'<Piece Extent="0 2 0 1 0 1"><PointData>\n</VTKFile>\n')
    write("vti/multipiece.vti", vti(simple + '  </Piece>\n  <Piece Extent="0 2 0 1 0 1">\n' + simple))
    write("vti/no_array.vti", vti(f'    <CellData><DataArray type="UInt8" Name="c" format="ascii">1 2</DataArray>'
                                  f'</CellData>\n'))
    write("vti/int64.vti", vti(f'    <PointData><DataArray type="Int64" Name="big" format="ascii">{text8}'
                               f'</DataArray></PointData>\n'))
    write("vti/lz4.vti", vti(simple, compressor="vtkLZ4DataCompressor"))
    write("vti/bad_base64.vti", vti('    <PointData><DataArray type="UInt8" Name="u" format="binary">'
                                    'DAAAAA$$AAAA</DataArray></PointData>\n'))
    b64 = base64.b64encode(header_ints([10], "UInt32") + pack("uint8")).decode()
    write("vti/size_mismatch.vti", vti(f'    <PointData><DataArray type="UInt8" Name="u" format="binary">{b64}'
                                       f'</DataArray></PointData>\n'))
    write("vti/truncated_appended.vti",
          vti('    <PointData><DataArray type="Float64" Name="d" format="appended" offset="0"/></PointData>\n',
              appended=b'  <AppendedData encoding="raw">\n   _' + header_ints([96], "UInt32") + bytes(20)))
    head, packed = zlib_blocks(pack("float64"), 32, "UInt32")
    packed = bytearray(packed)
    for k in range(4, 12):
        packed[k] ^= 0xA5
    b64 = base64.b64encode(head).decode() + base64.b64encode(bytes(packed)).decode()
    write("vti/corrupt_zlib.vti", vti(f'    <PointData><DataArray type="Float64" Name="d" format="binary">{b64}'
                                      f'</DataArray></PointData>\n', compressor="vtkZLibDataCompressor"))
    write("vti/bad_extent.vti", vti(simple, extent="0 2 0 1"))
    write("vti/flat_extent.vti", vti(simple, extent="0 5 0 1 0 0"))
    write("vti/header_type.vti", vti(simple, header_type="UInt16"))
    write("vti/multicomp.vti", vti(f'    <PointData><DataArray type="UInt8" Name="rgb" NumberOfComponents="3" '
                                   f'format="ascii">{text8} {text8} {text8}</DataArray></PointData>\n'))
    write("vti/offset_past.vti",
          vti('    <PointData><DataArray type="UInt8" Name="u" format="appended" offset="999"/></PointData>\n',
              appended=b'  <AppendedData encoding="raw">\n   _' + header_ints([12], "UInt32") + pack("uint8")))
    write("vti/absurd_blocks.vti",
          vti('    <PointData><DataArray type="UInt8" Name="u" format="appended" offset="0"/></PointData>\n',
              extent="0 99999 0 99999 0 99999", compressor="vtkZLibDataCompressor",
              appended=b'  <AppendedData encoding="raw">\n   _' + header_ints([1000000, 1000000000, 0], "UInt32")
              + bytes(16)))


# ---------------------------------------------------------------------------------- NIfTI
DT = {"uint8": 2, "int16": 4, "int32": 8, "float32": 16, "float64": 64, "int8": 256, "uint16": 512, "uint32": 768}


def nifti_header(typ="int16", endian="<", dims=(3, 2, 2), dim0=3, extra=(), pixdim=(1.0, 1.5, 2.0, 2.5),
                 datatype=None, bitpix=None, vox_offset=352.0, magic=b"n+1\0", sizeof_hdr=348, scl=(0.0, 0.0),
                 qform=0, sform=0, quat=(0, 0, 0, 0, 0, 0), srow=None):
    h = bytearray(348)
    e = endian
    struct.pack_into(e + "i", h, 0, sizeof_hdr)
    dim = [dim0, *dims, *extra]
    dim += [1] * (8 - len(dim))
    struct.pack_into(e + "8h", h, 40, *dim)
    size = struct.calcsize(CODE[typ])
    struct.pack_into(e + "hh", h, 70, DT[typ] if datatype is None else datatype,
                     8 * size if bitpix is None else bitpix)
    pd = list(pixdim) + [1.0] * (8 - len(pixdim))
    struct.pack_into(e + "8f", h, 76, *pd)
    struct.pack_into(e + "f", h, 108, vox_offset)
    struct.pack_into(e + "ff", h, 112, *scl)
    struct.pack_into(e + "hh", h, 252, qform, sform)
    struct.pack_into(e + "6f", h, 256, *quat)
    if srow is not None:
        struct.pack_into(e + "12f", h, 280, *srow)
    h[344:348] = magic
    return bytes(h)


def nifti_fixtures():
    # Little-endian int16, qform: 90 degrees about z (b=c=0, d=sin 45), translated; scaled values.
    d = math.sqrt(0.5)
    write("nifti/ramp_le.nii", nifti_header(qform=1, quat=(0, 0, d, 10, 20, 30), scl=(2.0, 1.0)) + bytes(4)
          + pack("int16"))
    # Big-endian float32, gzip, sform with a flipped x axis.
    hdr = nifti_header("float32", ">", pixdim=(1.0, 2.0, 3.0, 4.0), sform=2,
                       srow=(-2, 0, 0, 5, 0, 3, 0, 6, 0, 0, 4, 7), vox_offset=368.0)
    write("nifti/ramp_be.nii.gz", gz(hdr + bytes(20) + pack("float32", ">")))
    write("nifti/ramp_5d.nii", nifti_header("uint8", dim0=5, extra=(1, 1)) + bytes(4) + pack("uint8"))
    full = nifti_header("uint16") + bytes(4) + pack("uint16")
    write("nifti/ramp_members.nii.gz", gz(full[:200]) + gz(full[200:]))
    write("nifti/ramp.NII", nifti_header("float64") + bytes(4) + pack("float64"))

    body = bytes(4) + pack("int16")
    write("nifti/bad_sizeof.nii", nifti_header(sizeof_hdr=100) + body)
    write("nifti/nifti2.nii", nifti_header(sizeof_hdr=540) + body)
    write("nifti/ni1.nii", nifti_header(magic=b"ni1\0") + body)
    write("nifti/analyze.nii", nifti_header(magic=b"\0\0\0\0") + body)
    write("nifti/dim4.nii", nifti_header(dim0=4, extra=(2,)) + body + pack("int16"))
    write("nifti/dim2.nii", nifti_header(dim0=2, dims=(6, 2)) + body)
    write("nifti/rgb.nii", nifti_header(datatype=128, bitpix=24) + body * 2)
    write("nifti/int64.nii", nifti_header(datatype=1024, bitpix=64) + body * 4)
    write("nifti/bad_datatype.nii", nifti_header(datatype=3) + body)
    write("nifti/bitpix.nii", nifti_header(bitpix=8) + body)
    write("nifti/truncated.nii", nifti_header() + bytes(4) + pack("int16")[:10])
    write("nifti/truncated.nii.gz", gz(nifti_header() + bytes(4) + pack("int16"))[:-30])
    # The header describes all 4096 bytes, so the damage lies inside the samples (a stream that
    # held more than the samples would be refused for that before the damage is reached).
    bad = bytearray(gz(nifti_header("uint8", dims=(16, 16, 16)) + bytes(4) + bytes(range(256)) * 16))
    for k in range(60, 90):
        bad[k] ^= 0x77
    write("nifti/corrupt.nii.gz", bytes(bad))
    write("nifti/voxoffset.nii", nifti_header(vox_offset=1e9) + body)
    write("nifti/voxoffset_fraction.nii", nifti_header(vox_offset=352.5) + body)
    write("nifti/pixdim0.nii", nifti_header(pixdim=(1.0, 1.0, 0.0, 1.0)) + body)
    write("nifti/absurd.nii", nifti_header("float64", dims=(32767, 32767, 32767)) + bytes(100))
    write("nifti/header_short.nii", nifti_header()[:100])
    write("nifti/dim_negative.nii", nifti_header(dims=(3, -2, 2)) + body)


# -------------------------------------------------------------------------------- dispatch
def dispatch_fixtures():
    # Valid files under names whose extension says nothing: found by their magic bytes.
    write("dispatch/nrrd.volume", (ROOT / "nrrd/ramp_big.nrrd").read_bytes())
    write("dispatch/mha.volume", (ROOT / "metaimage/ramp_local.mha").read_bytes())
    write("dispatch/vtk.volume", (ROOT / "vtk/ramp_binary.vtk").read_bytes())
    write("dispatch/vti.volume", (ROOT / "vti/ramp_binary.vti").read_bytes())
    # ramp_le.nii without its scaling (scl_slope 0), so that the samples are the ramp itself.
    write("dispatch/nii.volume", nifti_header(qform=1, quat=(0, 0, math.sqrt(0.5), 10, 20, 30)) + bytes(4)
          + pack("int16"))
    write("dispatch/niigz.volume", (ROOT / "nifti/ramp_be.nii.gz").read_bytes())
    write("dispatch/RAMP.NRRD", (ROOT / "nrrd/ramp_big.nrrd").read_bytes())
    write("dispatch/ramp.Nii.Gz", (ROOT / "nifti/ramp_be.nii.gz").read_bytes())
    write("dispatch/headerless.volume", pack("uint8"))
    write("dispatch/random.gz", gz(b"not a nifti header at all" * 20))


# ----------------------------------------------------------------------------- fuzz regressions
def fuzz_fixtures():
    """Adversarial inputs for the paths the fuzzers target (extremes of every size and offset
    field). The fuzzers found no crash; if they do, the input goes into fuzz/ as well."""
    u8 = pack("uint8")
    write("fuzz/nrrd_huge_line_skip.nrrd", nrrd(["type: uchar", *BASE, "encoding: raw",
                                                 "line skip: 9223372036854775807"], u8))
    write("fuzz/nrrd_huge_byte_skip_gzip.nrrd", nrrd(["type: uchar", *BASE, "encoding: gzip",
                                                      "byte skip: 9223372036854775807"], gz(u8)))
    write("fuzz/nrrd_int64_extremes_pattern.nhdr",
          "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 3 2 2\nencoding: raw\n"
          "data file: x%d -9223372036854775808 9223372036854775807 1\n")
    write("fuzz/nrrd_wide_pattern.nhdr", "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 3 2 2\nencoding: raw\n"
                                        "data file: x%0999999999d 1 2 1\n")
    write("fuzz/nrrd_sizes_int64_min.nrrd", nrrd(["type: uchar", "dimension: 3",
                                                  "sizes: -9223372036854775808 2 2", "encoding: raw"], u8))
    write("fuzz/nrrd_binary_garbage_header.nrrd", b"NRRD0004\n" + bytes(range(256)) * 4)
    write("fuzz/nrrd_nan_directions.nrrd", nrrd(["type: uchar", *BASE, "encoding: raw", "space: RAS",
                                                 "space directions: (nan,0,0) (0,1,0) (0,0,1)"], u8))
    write("fuzz/mha_negative_compressed_size.mha", mha([*META, "CompressedData = True",
                                                        "CompressedDataSize = -5", "ElementType = MET_UCHAR",
                                                        "ElementDataFile = LOCAL"], zlib.compress(u8)))
    write("fuzz/mha_headersize_huge.mhd", mha([*META, "HeaderSize = 9223372036854775807",
                                               "ElementType = MET_UCHAR", "ElementDataFile = headersize.raw"]))
    write("fuzz/mha_list_of_nothing.mhd", mha([*META, "ElementType = MET_UCHAR", "ElementDataFile = LIST"]))
    write("fuzz/vtk_field_huge.vtk", "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET STRUCTURED_POINTS\n"
                                     "FIELD FieldData 1\nf 4611686018427387904 4 double\n")
    write("fuzz/vtk_point_data_negative.vtk", "# vtk DataFile Version 3.0\nt\nASCII\nDATASET STRUCTURED_POINTS\n"
                                              "DIMENSIONS 3 2 2\nPOINT_DATA -12\n")
    write("fuzz/vtk_lookup_table_huge.vtk", "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET STRUCTURED_POINTS\n"
                                            "DIMENSIONS 3 2 2\nPOINT_DATA 12\nLOOKUP_TABLE t 4611686018427387904\n")
    write("fuzz/vtk_bit_scalars.vtk", "# vtk DataFile Version 3.0\nt\nBINARY\nDATASET STRUCTURED_POINTS\n"
                                      "DIMENSIONS 3 2 2\nPOINT_DATA 12\nSCALARS b bit\nLOOKUP_TABLE default\n\x00\x00\n")
    big = header_ints([0xFFFFFFFFFFFFFFFF, 0xFFFFFFFFFFFFFFFF, 0], "UInt64")
    write("fuzz/vti_block_count_max.vti",
          vti('    <PointData><DataArray type="UInt8" Name="u" format="appended" offset="0"/></PointData>\n',
              header_type="UInt64", compressor="vtkZLibDataCompressor",
              appended=b'  <AppendedData encoding="raw">\n   _' + big))
    write("fuzz/vti_padding_in_the_middle.vti",
          vti('    <PointData><DataArray type="UInt8" Name="u" format="binary">DA==AAAA=A</DataArray></PointData>\n'))
    write("fuzz/vti_extent_extremes.vti", vti("", extent="-1152921504606846976 1152921504606846976 0 1 0 1"))
    write("fuzz/vti_offset_negative.vti",
          vti('    <PointData><DataArray type="UInt8" Name="u" format="appended" offset="-4"/></PointData>\n',
              appended=b'  <AppendedData encoding="raw">\n   _' + header_ints([12], "UInt32") + u8))
    write("fuzz/vti_appended_without_marker.vti", b'<?xml version="1.0"?>\n<VTKFile type="ImageData">'
                                                  b'<AppendedData encoding="raw">no underscore')
    write("fuzz/nifti_vox_offset_nan.nii", nifti_header(vox_offset=float("nan")) + bytes(28))
    write("fuzz/nifti_gzip_header_only.nii.gz", gz(nifti_header()[:100]))
    write("fuzz/nifti_quaternion_nan.nii", nifti_header(qform=1, quat=(float("nan"), 0, 0, 0, 0, 0)) + bytes(28))
    write("fuzz/nifti_sform_inf.nii", nifti_header(sform=1, srow=(float("inf"),) + (0.0,) * 11) + bytes(28))
    write("fuzz/empty.nii", b"")


raw_fixtures()
nrrd_fixtures()
metaimage_fixtures()
vtk_fixtures()
vti_fixtures()
nifti_fixtures()
dispatch_fixtures()
fuzz_fixtures()
