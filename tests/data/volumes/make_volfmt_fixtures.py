#!/usr/bin/env python3
"""Writes the TIFF, HDF5 and NIfTI-2/Analyze fixtures under tests/data/volumes/{tiff,hdf5,nifti2}
from the real volumes of tests/data/real (run with Debian's python3: numpy, tifffile, h5py).
The files are committed; this script documents how each was made. The TIFF and HDF5 files are
written by tifffile and h5py, independent of libtiff/libhdf5's writers that the C++ tests use;
the NIfTI-2 and Analyze headers are packed field by field from nifti2.h / Analyze 7.5's layout.

Sources: Bucky.raw (32 x 32 x 32 uint8) and HeadMRVolume.raw (48 x 62 x 42 uint8), x fastest.
"""
import gzip
import shutil
import struct
from pathlib import Path

import h5py
import numpy as np
import tifffile

ROOT = Path(__file__).resolve().parent
REAL = ROOT.parent / "real"


def bucky():  # (z, y, x)
    return np.fromfile(REAL / "bucky/Bucky.raw", np.uint8).reshape(32, 32, 32)


def headmr():
    return np.fromfile(REAL / "HeadMRVolume/HeadMRVolume.raw", np.uint8).reshape(42, 62, 48)


def clean(d):
    p = ROOT / d
    if p.exists():
        shutil.rmtree(p)
    p.mkdir(parents=True)
    return p


# ------------------------------------------------------------------------------------ TIFF
def claimed_tiff(width, height, compression):
    """A little-endian TIFF of two identical IFDs whose one strip is 10 bytes, whatever the size."""
    entries = [(256, 4, width), (257, 4, height), (258, 3, 8), (259, 3, compression), (262, 3, 1),
               (273, 4, 8), (277, 3, 1), (278, 4, height), (279, 4, 10)]
    ifd_size = 2 + 12 * len(entries) + 4
    first = 8 + 10
    out = bytearray(b"II*\0" + struct.pack("<I", first) + bytes(10))
    for i in range(2):
        next_ifd = first + ifd_size if i == 0 else 0
        out += struct.pack("<H", len(entries))
        for tag, typ, value in entries:
            out += struct.pack("<HHI", tag, typ, 1) + (struct.pack("<HH", value, 0) if typ == 3 else struct.pack("<I", value))
        out += struct.pack("<I", next_ifd)
    return bytes(out)


def tiff_fixtures():
    t = clean("tiff")
    b = bucky()
    # Multi-page, big-endian, float32, zlib, ImageJ metadata.
    tifffile.imwrite(t / "bucky_f32_imagej.tif", (b.astype(np.float32) - 100) / 4, imagej=True,
                     resolution=(1 / 0.5, 1 / 0.25), metadata={"axes": "ZYX", "spacing": 2.0, "unit": "micron"}, byteorder=">", compression="zlib")
    # Tiled int16, LZMA; uint32 with the horizontal predictor; int8, float64 uncompressed strips.
    tifffile.imwrite(t / "bucky_i16_tiled_lzma.tif", (b.astype(np.int16) - 128) * 100, tile=(16, 16),
                     compression="lzma", photometric="minisblack")
    tifffile.imwrite(t / "bucky_u32_zlib.tif", b.astype(np.uint32) * 1000003, compression="zlib", predictor=True,
                     rowsperstrip=5, photometric="minisblack")
    tifffile.imwrite(t / "bucky_i8.tif", (b.astype(np.int16) - 128).astype(np.int8), photometric="minisblack")
    tifffile.imwrite(t / "bucky_f64.tif", b.astype(np.float64) / 8, photometric="minisblack", rowsperstrip=7,
                     compression="lzma")
    # A stack of 2D files bucky_1.tif ... bucky_32.tif (natural order differs from name order).
    s = t / "stack"
    s.mkdir()
    for z in range(32):
        tifffile.imwrite(s / f"bucky_{z + 1}.tif", b[z], photometric="minisblack")
    # ---- malformed
    data = (t / "bucky_u32_zlib.tif").read_bytes()
    (t / "truncated.tif").write_bytes(data[: len(data) // 2])
    (t / "not_a_tiff.tif").write_bytes(b"P5\n32 32\n255\n" + bytes(64))
    with tifffile.TiffWriter(t / "mismatch.tif") as w:
        w.write(b[0], photometric="minisblack")
        w.write(b[1, :16], photometric="minisblack")
    with tifffile.TiffWriter(t / "mixed_types.tif") as w:
        w.write(b[0], photometric="minisblack")
        w.write(b[1].astype(np.uint16), photometric="minisblack")
    tifffile.imwrite(t / "int64.tif", b[:2].astype(np.int64), photometric="minisblack")
    tifffile.imwrite(t / "hyperstack.tif", np.stack([b[:4], b[:4]], axis=1), imagej=True, metadata={"axes": "ZCYX"})  # (z, c, y, x)
    # Two pages claiming 3000 x 3000 samples from 10 bytes of strip data: refused before allocating.
    for name, compression in (("absurd_deflate.tif", 8), ("absurd_none.tif", 1)):
        (t / name).write_bytes(claimed_tiff(3000, 3000, compression))
    cmap = np.tile(np.arange(256, dtype=np.uint16) * 257, (3, 1))
    tifffile.imwrite(t / "palette.tif", b[:2], photometric="palette", colormap=cmap)
    tifffile.imwrite(t / "bilevel.tif", b[:2] > 128, photometric="minisblack")
    tifffile.imwrite(t / "imagej_contiguous.tif", b[:2], description="ImageJ=1.53c\nimages=5\nslices=5\n",
                     photometric="minisblack", metadata=None)
    m = t / "stack_mismatch"
    m.mkdir()
    tifffile.imwrite(m / "a1.tif", b[0], photometric="minisblack")
    tifffile.imwrite(m / "a2.tif", b[1, :, :20], photometric="minisblack")
    mp = t / "stack_multipage"
    mp.mkdir()
    tifffile.imwrite(mp / "a1.tif", b[0], photometric="minisblack")
    tifffile.imwrite(mp / "a2.tif", b[1:3], photometric="minisblack")


# ------------------------------------------------------------------------------------ HDF5
def hdf5_fixtures():
    h = clean("hdf5")
    b = bucky()
    with h5py.File(h / "bucky.h5", "w") as f:
        f.create_dataset("volume", data=b)  # contiguous uint8
        g = f.create_group("group")
        d = g.create_dataset("chunked_gzip", data=b.astype(">u2") * 257, chunks=(8, 8, 8), compression="gzip",
                             shuffle=True)
        d.attrs["spacing"] = [0.5, 0.75, 1.25]
        d.attrs["origin"] = [1.0, 2.0, 3.0]
        e = f.create_dataset("em/float32", data=(b.astype(np.float32) - 64) / 2, chunks=(4, 32, 32),
                             compression="gzip")
        e.attrs["element_size_um"] = [3.0, 2.0, 1.0]  # z, y, x
        f.create_dataset("int32_be", data=b.astype(">i4") - 1000, chunks=(16, 16, 16), compression="gzip")
        f.create_dataset("flat2d", data=b[0])
        f.create_dataset("cplx", data=b[:2].astype(np.complex64))
        f.create_dataset("int64", data=b[:2].astype(np.int64))
        bad = f.create_dataset("bad_spacing", data=b[:2])
        bad.attrs["spacing"] = [1.0, 2.0]
        neg = f.create_dataset("negative_spacing", data=b[:2])
        neg.attrs["spacing"] = [1.0, -2.0, 1.0]
    with h5py.File(h / "single.h5", "w") as f:
        f.create_dataset("only", data=headmr().astype(np.float64) * 0.5, chunks=(7, 31, 48), compression="gzip")
        f.create_dataset("label", data=np.arange(5))
    # LZF is h5py's own filter, absent from libhdf5: the read fails with HDF5's reason.
    with h5py.File(h / "lzf.h5", "w") as f:
        f.create_dataset("v", data=b[:4], chunks=(2, 16, 16), compression="lzf")
    data = (h / "bucky.h5").read_bytes()
    (h / "truncated.h5").write_bytes(data[:3000])


# ---------------------------------------------------------------------------- NIfTI-2, Analyze
def nifti2_header(dtype_code, bitpix, dims, pixdim, endian="<", magic=b"n+2\0\r\n\032\n", vox_offset=544,
                  scl=(0.0, 0.0), sform=None):
    h = bytearray(540)
    e = endian
    struct.pack_into(e + "i", h, 0, 540)
    h[4:12] = magic
    struct.pack_into(e + "hh", h, 12, dtype_code, bitpix)
    struct.pack_into(e + "8q", h, 16, 3, *dims, 1, 1, 1, 1)
    struct.pack_into(e + "8d", h, 104, 1.0, *pixdim, 1, 1, 1, 1)
    struct.pack_into(e + "q", h, 168, vox_offset)
    struct.pack_into(e + "dd", h, 176, *scl)
    if sform is not None:
        struct.pack_into(e + "ii", h, 344, 0, 1)  # qform_code 0, sform_code 1 (scanner)
        struct.pack_into(e + "12d", h, 400, *sform)
    return bytes(h)


def analyze_header(dtype_code, bitpix, dims, pixdim, magic=b"\0\0\0\0", scl=(0.0, 0.0)):
    h = bytearray(348)
    struct.pack_into("<i", h, 0, 348)
    struct.pack_into("<8h", h, 40, 4, *dims, 1, 0, 0, 0)  # Analyze: dim[0] = 4 with a unit 4th axis
    struct.pack_into("<hh", h, 70, dtype_code, bitpix)
    struct.pack_into("<8f", h, 76, 0.0, *pixdim, 0, 0, 0, 0)
    struct.pack_into("<f", h, 108, 0.0)  # vox_offset: the .img starts with the samples
    struct.pack_into("<ff", h, 112, *scl)
    h[252] = 0  # orient: transverse unflipped
    h[344:348] = magic
    return bytes(h)


def nifti2_fixtures():
    n = clean("nifti2")
    hm = headmr()
    b = bucky()
    # NIfTI-2, gzip, int16 stored, slope 1 intercept -1024: stays int16 (a CT-like shift).
    hdr = nifti2_header(4, 16, (48, 62, 42), (4.0, 4.0, 4.0), scl=(1.0, -1024.0),
                        sform=(-4, 0, 0, 90, 0, 4, 0, -120, 0, 0, 4, -80))
    (n / "headmr_n2.nii.gz").write_bytes(gzip.compress(hdr + bytes(4) + hm.astype("<i2").tobytes(), mtime=0))
    # NIfTI-2 big-endian uint8, slope 0.5 intercept 3: float32.
    hdr = nifti2_header(2, 8, (32, 32, 32), (1.0, 2.0, 3.0), endian=">", scl=(0.5, 3.0))
    (n / "bucky_n2_be.nii").write_bytes(hdr + bytes(4) + b.tobytes())
    # NIfTI-1 pair ("ni1"), uint8, slope 1 intercept -10: results below 0, widened to int16.
    h1 = bytearray(analyze_header(2, 8, (32, 32, 32), (1.5, 1.5, 1.5), magic=b"ni1\0", scl=(1.0, -10.0)))
    struct.pack_into("<8h", h1, 40, 3, 32, 32, 32, 1, 1, 1, 1)
    (n / "bucky_ni1.hdr").write_bytes(bytes(h1))
    (n / "bucky_ni1.img").write_bytes(b.tobytes())
    # Plain Analyze 7.5 pair, uint8, no scale.
    (n / "headmr_analyze.hdr").write_bytes(analyze_header(2, 8, (48, 62, 42), (4.0, 4.0, 4.0)))
    (n / "headmr_analyze.img").write_bytes(hm.tobytes())
    # NIfTI-2 pair ("ni2") with its .img gzip-compressed, uint8 shifted by +10 (fits uint8 up to 245 only:
    # HeadMR's maximum 255 + 10 does not, so int16).
    (n / "headmr_ni2.hdr").write_bytes(nifti2_header(2, 8, (48, 62, 42), (4.0, 4.0, 4.0),
                                                     magic=b"ni2\0\r\n\032\n", vox_offset=0, scl=(1.0, 10.0)))
    (n / "headmr_ni2.img").write_bytes(gzip.compress(hm.tobytes(), mtime=0))
    # ---- malformed
    (n / "bad_magic.nii").write_bytes(nifti2_header(2, 8, (2, 2, 2), (1, 1, 1), magic=b"n+1\0\0\0\0\0") + bytes(12))
    (n / "short.nii").write_bytes(nifti2_header(2, 8, (2, 2, 2), (1, 1, 1))[:300])
    (n / "orphan.hdr").write_bytes(analyze_header(2, 8, (2, 2, 2), (1, 1, 1)))
    (n / "pair_short.hdr").write_bytes(analyze_header(2, 8, (4, 4, 4), (1, 1, 1)))
    (n / "pair_short.img").write_bytes(bytes(60))
    (n / "ni2_as_nii.nii").write_bytes(nifti2_header(2, 8, (2, 2, 2), (1, 1, 1), magic=b"ni2\0\r\n\032\n",
                                                     vox_offset=0))


if __name__ == "__main__":
    tiff_fixtures()
    hdf5_fixtures()
    nifti2_fixtures()
