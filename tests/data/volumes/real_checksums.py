#!/usr/bin/env python3
"""Independent reference values for the reader tests on the real volumes.

Decodes each file in tests/data/real with the Python standard library only (struct, gzip,
zlib, base64), without sharing any code with the C++ readers, and prints per volume: dims,
sample type, the sum of all samples (as a float64 accumulated in file order) and the 64-bit
FNV-1a hash of the samples' little-endian bytes. The numbers are pasted into
tests/io/test_volume_real.cpp.
"""
import base64
import gzip
import re
import struct
import sys
import zlib
from pathlib import Path

DATA = Path(sys.argv[1] if len(sys.argv) > 1 else "tests/data/real")
FMT = {"uint8": "B", "int8": "b", "uint16": "H", "int16": "h", "uint32": "I", "int32": "i",
       "float32": "f", "float64": "d"}


def fnv1a(data):
    h = 0xcbf29ce484222325
    for b in data:
        h ^= b
        h = (h * 0x100000001b3) & 0xFFFFFFFFFFFFFFFF
    return h


def report(name, dims, typ, raw, endian):
    n = dims[0] * dims[1] * dims[2]
    size = struct.calcsize(FMT[typ])
    assert len(raw) == n * size, (name, len(raw), n * size)
    values = struct.unpack(endian + str(n) + FMT[typ], raw)
    little = struct.pack("<" + str(n) + FMT[typ], *values)
    total = 0.0
    for v in values:
        total += float(v)
    print(f"{name}: dims {dims} {typ} sum {total!r} fnv1a 0x{fnv1a(little):016x}ull")


def main():
    raw = (DATA / "bucky/Bucky.raw").read_bytes()
    report("bucky", (32, 32, 32), "uint8", raw, "<")

    raw = (DATA / "nucleon/nucleon.raw").read_bytes()
    report("nucleon", (41, 41, 41), "uint8", raw[: 41 ** 3], "<")

    raw = b"".join((DATA / f"headsq/quarter.{i}").read_bytes() for i in range(1, 94))
    report("headsq", (64, 64, 93), "int16", raw, "<")

    raw = (DATA / "HeadMRVolume/HeadMRVolume.raw").read_bytes()
    report("HeadMRVolume", (48, 62, 42), "uint8", raw, "<")

    raw = zlib.decompress((DATA / "frogtissue/frogtissue.zraw").read_bytes())
    report("frogtissue", (500, 470, 136), "uint8", raw, "<")

    for name, dims, typ in (("ironProt", (68, 68, 68), "uint8"), ("carotid", (76, 49, 45), "float32")):
        data = (DATA / f"{name}/{name}.vtk").read_bytes()
        start = data.index(b"LOOKUP_TABLE default\n") + len(b"LOOKUP_TABLE default\n")
        n = dims[0] * dims[1] * dims[2] * struct.calcsize(FMT[typ])
        report(name, dims, typ, data[start:start + n], ">")

    text = (DATA / "hydrogen/hydrogen.vti").read_text()
    b64 = re.search(r'format="binary"[^>]*>\s*([A-Za-z0-9+/=\s]+?)\s*</DataArray>', text).group(1)
    b64 = "".join(b64.split())
    header_len = 4 * 3                      # UInt32 nblocks, blocksize, lastblocksize
    head = base64.b64decode(b64[:16])
    nblocks = struct.unpack("<I", head[:4])[0]
    header_len = 4 * (3 + nblocks)
    header_chars = 4 * ((header_len + 2) // 3)
    header = base64.b64decode(b64[:header_chars])[:header_len]
    sizes = struct.unpack("<" + str(nblocks) + "I", header[12:])
    packed = base64.b64decode(b64[header_chars:])
    raw, at = b"", 0
    for s in sizes:
        raw += zlib.decompress(packed[at:at + s])
        at += s
    report("hydrogen", (64, 64, 64), "float32", raw, "<")

    data = gzip.decompress((DATA / "avg152T1/avg152T1_RL_nifti.nii.gz").read_bytes())
    report("avg152T1", (91, 109, 91), "uint8", data[352:352 + 91 * 109 * 91], ">")


main()
