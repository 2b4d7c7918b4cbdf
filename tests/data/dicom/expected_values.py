#!/usr/bin/env python3
"""Recomputes, with pydicom (Debian's python3-pydicom), the pixel values that
tests/io/test_volume_dicom.cpp asserts for the files in this folder: for each file the stored
(not rescaled) values' sum, min, max and the samples at a few (frame, row, column) positions.
Usage: tests/data/dicom/expected_values.py  (from anywhere)"""
import os
import numpy as np
import pydicom

HERE = os.path.dirname(os.path.abspath(__file__))
POINTS = [(0, 0, 0), (0, 5, 7), (-1, 9, 9), (-1, 3, 2)]
FILES = ["CT_small.dcm", "MR_small.dcm", "MR_small_implicit.dcm", "MR_small_bigendian.dcm",
         "MR_small_RLE.dcm", "MR_small_jp2klossless.dcm", "693_J2KI.dcm", "rtdose.dcm",
         "rtdose_rle.dcm", "rtdose_expb.dcm"]
for name in FILES:
    ds = pydicom.dcmread(os.path.join(HERE, name))
    a = ds.pixel_array
    if a.ndim == 2:
        a = a[np.newaxis]
    values = [int(a[f, r, c]) for f, r, c in POINTS]
    print(f"{name}: sum {int(a.astype(np.int64).sum())} min {int(a.min())} max {int(a.max())} "
          f"at (frame,row,col) {POINTS}: {values}")
