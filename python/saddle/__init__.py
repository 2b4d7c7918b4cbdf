"""saddle: topologically correct isosurfaces of 3-D volumes.

A drop-in for :func:`skimage.measure.marching_cubes` (:func:`marching_cubes`), and saddle's
own interface: :func:`extract`, :class:`Extractor`, :func:`read_volume`, :func:`write_mesh`,
:func:`read_mesh` and :func:`verify`.

Axis order
----------
A NumPy array of shape ``(A, B, C)`` holds ``nz = A``, ``ny = B``, ``nx = C`` samples: saddle's
x axis is the array's *last* axis (the contiguous one of a C-order array), so a C-order array
has exactly the bytes of a raw file ``saddle extract --dims C B A`` reads. :func:`marching_cubes`
speaks scikit-image's language (vertex columns, ``spacing`` in array-axis order); every other
function speaks saddle's: ``(x, y, z)`` columns, ``spacing``/``origin`` as ``(x, y, z)``, as the
command-line tool does. See docs/python.md.
"""

from __future__ import annotations

import os as _os

import numpy as _np

from . import _saddle

__all__ = [
    "marching_cubes",
    "extract",
    "Extractor",
    "Mesh",
    "Volume",
    "Report",
    "Check",
    "read_volume",
    "read_mesh",
    "write_mesh",
    "verify",
    "Cancelled",
    "retained_working_memory",
    "release_working_memory",
]

Mesh = _saddle.Mesh
Volume = _saddle.Volume
Report = _saddle.Report
Check = _saddle.Check
Cancelled = _saddle.Cancelled

_SUPPORTED = ("uint8", "int8", "uint16", "int16", "uint32", "int32", "float32", "float64", "bool")
# The same types as (kind, itemsize): read from the dtype without building its name, which
# NumPy assembles in Python on every access.
_SUPPORTED_KINDS = frozenset({("u", 1), ("i", 1), ("u", 2), ("i", 2), ("u", 4), ("i", 4), ("f", 4), ("f", 8),
                              ("b", 1)})
_IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
# marching_cubes's default spacing: the default object itself needs no conversion.
_UNIT = (1.0, 1.0, 1.0)
_METHODS = {"saddle": "saddle", "lewiner": "saddle", "lorensen": "saddle", "greedy": "greedy", "mc": "mc"}


def _triple(value, name):
    try:
        t = tuple(float(x) for x in value)
    except TypeError:
        raise ValueError(f"{name}: expected three numbers, got {value!r}") from None
    if len(t) != 3:
        raise ValueError(f"{name}: expected three numbers, got {len(t)}")
    return t


def _direction(value):
    if value is None:
        return _IDENTITY
    d = _np.asarray(value, dtype=_np.float64)
    if d.shape != (3, 3):
        raise ValueError(f"direction: expected a 3x3 matrix, got shape {d.shape}")
    return tuple(float(x) for x in d.reshape(9))


def _samples(volume, convert):
    """The array saddle reads: the caller's own memory whenever its dtype is supported.

    ``convert`` (marching_cubes) turns other dtypes into float32/float64 as scikit-image does;
    otherwise they are refused.
    """
    a = volume if isinstance(volume, _np.ndarray) else _np.asarray(volume)
    if a.ndim != 3:
        raise ValueError(f"volume: the array has {a.ndim} dimensions; a volume needs 3")
    if not a.flags.aligned:  # samples are read as typed values: a rare unaligned array is copied
        a = a.copy()
    dt = a.dtype
    if (dt.kind, dt.itemsize) in _SUPPORTED_KINDS and dt.isnative:
        return a.view(_np.uint8) if dt.kind == "b" else a
    if not convert:
        raise ValueError(
            f"volume: unsupported sample type {a.dtype} (hint: use one of {', '.join(_SUPPORTED)}, "
            "in the machine's byte order)")
    if a.dtype.kind == "f" and a.dtype.itemsize <= 4:
        return a.astype(_np.float32)
    if a.dtype.kind in "fiu":
        return a.astype(_np.float64)
    raise ValueError(f"volume: unsupported sample type {a.dtype}")


def marching_cubes(volume, level=None, *, spacing=_UNIT, gradient_direction='descent',
                   step_size=1, allow_degenerate=True, method='saddle', mask=None, threads=0):
    """Marching cubes algorithm to find surfaces in 3d volumetric data.

    A drop-in for ``skimage.measure.marching_cubes`` (scikit-image 0.19): same arguments, same
    return values and dtypes, same vertex order of columns and the same triangle winding, but
    meshes that are topologically correct for the trilinear interpolant of the samples, with
    no cracks and no degenerate triangles, computed on all cores without copying the volume.

    Parameters
    ----------
    volume : (M, N, P) array
        Input data volume to find isosurfaces. uint8, int8, uint16, int16, uint32, int32,
        float32, float64 and bool arrays (bool as 0/1) are read in place, in any memory order
        (C, Fortran, strided views, ``np.memmap``); other dtypes are converted (a copy):
        float16 to float32, int64/uint64 to float64.
    level : float, optional
        Contour value to search for isosurfaces in `volume`. If not given or None, the average
        of the min and max of vol is used (0.5 for bool arrays). Must lie within the data
        range.
    spacing : length-3 tuple of floats, optional
        Voxel spacing in spatial dimensions corresponding to numpy array indexing dimensions
        (M, N, P) as in `volume`.
    gradient_direction : string, optional
        Controls if the mesh was generated from an isosurface with gradient descent toward
        objects of interest (the default), or the opposite, considering the *left-hand* rule.
        The two options are:

        * descent : Object was greater than exterior
        * ascent : Exterior was greater than object
    step_size : int, optional
        Step size in voxels. Default 1. Larger steps yield faster but coarser results: the
        samples ``volume[::step_size, ::step_size, ::step_size]`` are meshed, and the result is
        topologically correct for them.
    allow_degenerate : bool, optional
        Accepted for compatibility. saddle never produces degenerate (zero-area) triangles,
        so the result has none whatever the value. As in scikit-image, False returns int64
        faces and float32 vertices.
    method : str, optional
        'saddle' (default): asymptotic decider on faces, exact interior test, topologically
        correct. 'lewiner' and 'lorensen' are accepted so that existing code runs unchanged and
        are **mapped to 'saddle'**. 'greedy' (Natarajan's ambiguity rule, crack-free) and 'mc'
        (classic marching cubes, cracks on ambiguous faces) are saddle's other methods.
    mask : (M, N, P) array, optional
        Boolean array. As in scikit-image, the cell whose lowest corner is ``(i, j, k)`` (in
        steps) is meshed only when ``mask[i + s, j + s, k + s]`` is True, ``s = step_size``:
        the mask is read at each cell's highest corner. A cell that is not meshed contributes
        no triangles, so the surface ends at the mask's edge.
    threads : int, optional
        saddle's addition: worker threads, 0 (default) for all hardware threads. The mesh is
        the same for any value.

    Returns
    -------
    verts : (V, 3) array
        Spatial coordinates for V unique mesh vertices. Coordinate order matches input
        `volume` (M, N, P). float32; float64 when `spacing` is not (1, 1, 1) (as scikit-image).
    faces : (F, 3) array
        Define triangular faces via referencing vertex indices from ``verts``. int32 (int64
        with ``allow_degenerate=False``). Wound so that, by the left-hand rule, faces point
        toward decreasing values for 'descent' and increasing values for 'ascent'.
    normals : (V, 3) array
        The normal direction at each vertex, as calculated from the data: unit vectors toward
        decreasing values (the negative gradient), in index space, like scikit-image's.
    values : (V, ) array
        Gives a measure for the maximum value of the data in the local region near each
        vertex: scikit-image's measure, the largest spread of corner values (relative to
        `level`) over the cells that use the vertex.

    Raises
    ------
    ValueError
        Bad arguments, a level outside the data range, NaN or Inf samples.
    RuntimeError
        No surface found at the given iso value.
    MemoryError
        The mesh does not fit in memory or in int32 indices.
    KeyboardInterrupt
        Ctrl-C during the extraction (it stops within a fraction of a second).

    See Also
    --------
    saddle.extract : saddle's own interface, with meshes in (x, y, z) world coordinates.
    saddle.verify : checks a mesh against the exact topology.

    Notes
    -----
    saddle follows B. K. Natarajan, *On Generating Topologically Correct Isosurfaces from
    Uniform Samples* (1991), completed with an exact interior test. On volumes without
    ambiguous cells it returns the same vertices (to float32 rounding) and triangles as
    scikit-image's Lewiner method, in another order. Where cells are ambiguous it follows the
    trilinear interpolant; ``saddle.verify`` certifies the result.

    The arrays returned for ``allow_degenerate=True`` and ``spacing=(1, 1, 1)`` (with or without
    a mask) are views of the C++ result, written once in this layout (no copy).

    Examples
    --------
    >>> import numpy as np, saddle
    >>> z, y, x = np.mgrid[:32, :32, :32]
    >>> ball = ((x - 16) ** 2 + (y - 16) ** 2 + (z - 16) ** 2).astype(np.float32)
    >>> verts, faces, normals, values = saddle.marching_cubes(ball, 100.5)
    >>> verts.dtype, faces.dtype, verts.shape[1]
    (dtype('float32'), dtype('int32'), 3)
    """
    if method not in _METHODS:
        raise ValueError("method should be one of 'saddle', 'lewiner', 'lorensen', 'greedy' or 'mc'.")
    if gradient_direction not in ("descent", "ascent"):
        raise ValueError(f"Incorrect input {gradient_direction} in `gradient_direction`, see docstring.")
    if isinstance(volume, Volume):
        volume = volume.samples
    if not isinstance(volume, _np.ndarray) or volume.ndim != 3:
        raise ValueError('Input volume should be a 3D numpy array.')
    if volume.shape[0] < 2 or volume.shape[1] < 2 or volume.shape[2] < 2:
        raise ValueError("Input array must be at least 2x2x2.")
    if spacing is not _UNIT:
        spacing = _triple(spacing, "spacing")
    step_size = int(step_size)
    if step_size < 1:
        raise ValueError('step_size must be at least one.')
    a = _samples(volume, convert=True)
    if level is not None:
        level = float(level)
    m = None
    if mask is not None:
        mask = _np.asarray(mask)
        if mask.shape != volume.shape:
            raise ValueError('volume and mask must have the same shape.')
        m = mask.view(_np.uint8) if mask.dtype == _np.bool_ else (mask != 0).view(_np.uint8)
    sub = a
    if step_size > 1:   # (the whole array has at least 2 samples along each axis)
        sub = a[::step_size, ::step_size, ::step_size]
        if min(sub.shape) < 2:
            raise RuntimeError('No surface found at the given iso value.')
        if m is not None:
            m = m[::step_size, ::step_size, ::step_size]   # read at each cell's highest corner
    _, verts, faces, normals, values = _saddle._marching_cubes(
        a, sub, level, _METHODS[method], step_size, gradient_direction == "descent", m, int(threads))
    if not len(verts):
        raise RuntimeError('No surface found at the given iso value.')
    if spacing != (1.0, 1.0, 1.0):
        verts = verts * _np.array(spacing)
    if not allow_degenerate:
        return verts.astype(_np.float32, copy=False), faces.astype(_np.int64), normals, values
    return verts, faces, normals, values


def extract(volume, iso, *, spacing=None, origin=None, direction=None, method="saddle",
            normals=False, values=False, flip=False, frame="world", threads=0, progress=None,
            closed=False, smooth=0, interpolant="trilinear"):
    """Extract the isosurface ``F = iso`` as a :class:`Mesh` (saddle's own interface).

    Parameters
    ----------
    volume : (nz, ny, nx) array or saddle.Volume
        The samples; x is the array's last axis. Arrays of the supported dtypes (uint8, int8,
        uint16, int16, uint32, int32, float32, float64; bool as uint8) are read as they lie in
        memory; a :class:`Volume` brings its own spacing, origin and direction.
    iso : float
        The threshold. Samples ``>= iso`` are inside ("black").
    spacing, origin : 3 floats, optional
        ``(x, y, z)`` as on the command line (``--spacing``, ``--origin``); default 1 and 0,
        or the Volume's.
    direction : (3, 3) array, optional
        Columns are the world directions of the x, y, z index axes (default identity).
    method : {'saddle', 'greedy', 'mc'}
        See docs/algorithms.md.
    normals, values : bool
        Compute per-vertex gradient normals / interpolated values.
    flip : bool
        Reverse the orientation (normals toward increasing values).
    frame : {'world', 'axis-aligned', 'index'}
        Coordinates of the positions: ``origin + D (spacing * index)``, ``origin + spacing *
        index``, or sample indices.
    threads : int
        Worker threads, 0 for all hardware threads; the mesh is the same for any value.
    progress : callable, optional
        Called with fractions from 0 to 1 on the calling thread, every few tens of
        milliseconds; returning False stops the work and raises :class:`Cancelled`, an
        exception it raises propagates.
    closed : bool
        Close the surface on the volume's box faces, so that every component is a closed,
        oriented solid bounding ``{F >= iso}`` within the box (``{F < iso}`` with ``flip``);
        ``saddle verify --closed`` checks it (``saddle extract --closed``). Refused with
        ``method='mc'``, ``smooth`` and a non-trilinear ``interpolant``.
    smooth : int
        Constrained Taubin smoothing iterations (``--smooth``): vertices stay on their grid
        edges and in their cells, so the topology certificate is kept.
    interpolant : {'trilinear', 'smoothstep'}
        The surface the vertices lie on (``--interpolant``); the triangles are the same.

    Returns
    -------
    Mesh
        ``vertices`` (V, 3) float32 ``(x, y, z)``, ``faces`` (F, 3) uint32, ``normals`` (V, 3)
        float32, ``values`` (V,) float32 (each None unless asked for; empty arrays when the
        surface is empty, like the vertices): NumPy views of the C++ mesh. The
        same mesh, bit for bit, as ``saddle extract`` writes for the same samples. Triangles
        wind counter-clockwise seen from the side where ``F < iso`` (right-hand normals toward
        decreasing values).

    Raises
    ------
    ValueError
        Bad arguments, NaN/Inf samples (the same message as the command line).
    MemoryError
        The mesh does not fit in memory or in 32-bit indices.
    KeyboardInterrupt
        Ctrl-C during the extraction.
    """
    iso = float(iso)
    if isinstance(volume, Volume):
        if spacing is not None or origin is not None or direction is not None:
            raise ValueError("extract: a saddle.Volume brings its own spacing, origin and direction")
        return _saddle._extract_volume(volume, iso, method, bool(normals), bool(values), bool(flip), frame,
                                       int(threads), progress, bool(closed), int(smooth), interpolant)
    a = _samples(volume, convert=False)
    return _saddle._extract_array(
        a, iso, _triple(spacing if spacing is not None else (1, 1, 1), "spacing"),
        _triple(origin if origin is not None else (0, 0, 0), "origin"), _direction(direction), method,
        bool(normals), bool(values), bool(flip), frame, int(threads), progress, bool(closed), int(smooth),
        interpolant)


class Extractor:
    """A volume prepared for several thresholds (its min-max octree is built once).

    Parameters
    ----------
    volume : (nz, ny, nx) array or saddle.Volume
        As for :func:`extract`. The Extractor keeps a reference to it: the array stays alive
        as long as the Extractor (do not modify it meanwhile).
    spacing, origin, direction, threads
        As for :func:`extract`.
    progress : callable, optional
        Watches (and may stop) the NaN/Inf scan and the octree build, as for :func:`extract`.

    Examples
    --------
    >>> ex = saddle.Extractor(samples)          # doctest: +SKIP
    >>> skin, bone = ex.extract(500.0), ex.extract(1150.0)   # doctest: +SKIP
    """

    def __init__(self, volume, *, spacing=None, origin=None, direction=None, threads=0, progress=None):
        if isinstance(volume, Volume):
            if spacing is not None or origin is not None or direction is not None:
                raise ValueError("Extractor: a saddle.Volume brings its own spacing, origin and direction")
            source = volume
        else:
            source = _samples(volume, convert=False)
        self._impl = _saddle._Extractor(
            source, _triple(spacing if spacing is not None else (1, 1, 1), "spacing"),
            _triple(origin if origin is not None else (0, 0, 0), "origin"), _direction(direction), int(threads),
            progress)
        self.volume = volume

    def extract(self, iso, *, method="saddle", normals=False, values=False, flip=False, frame="world",
                threads=0, progress=None, closed=False, smooth=0, interpolant="trilinear"):
        """The isosurface at `iso`, as :func:`extract` returns it; safe from several threads."""
        return self._impl.extract(float(iso), method, bool(normals), bool(values), bool(flip), frame,
                                  int(threads), progress, bool(closed), int(smooth), interpolant)


def read_volume(path, *, dims=None, dtype=None, endian=None, header_skip=None, spacing=None, origin=None):
    """Read a volume file (raw, NRRD, MetaImage, VTK legacy, VTI, NIfTI-1).

    Parameters
    ----------
    path : str or os.PathLike
    dims : 3 ints, optional
        ``(nx, ny, nz)`` of a raw file (``--dims``).
    dtype : str or numpy dtype, optional
        Sample type of a raw file (``--type``).
    endian : {'little', 'big'}, optional
    header_skip : int, optional
        Bytes before the samples of a raw file.
    spacing, origin : 3 floats, optional
        ``(x, y, z)``; override the header.

    Returns
    -------
    Volume
        ``samples``: an (nz, ny, nx) array that is a view of the volume saddle read (no copy;
        it keeps the Volume alive), ``spacing`` and ``origin`` ``(x, y, z)``, ``direction``
        (3, 3), ``format``, ``space``.

    Raises
    ------
    FileNotFoundError
        The file does not exist.
    ValueError
        Malformed, truncated or unsupported files (the command line's message).
    MemoryError
        Absurd sizes or no memory for the samples.
    """
    path = _os.fspath(path)
    if not _os.path.exists(path):
        raise FileNotFoundError(2, "No such file or directory", path)
    if dtype is not None:
        dtype = _np.dtype(dtype).name if not isinstance(dtype, str) else dtype
    return _saddle._read_volume(
        path, tuple(int(d) for d in dims) if dims is not None else None, dtype, endian,
        int(header_skip) if header_skip is not None else None,
        _triple(spacing, "spacing") if spacing is not None else None,
        _triple(origin, "origin") if origin is not None else None)


def _as_mesh(mesh):
    if isinstance(mesh, Mesh):
        return mesh
    if isinstance(mesh, tuple) and 2 <= len(mesh) <= 4:
        verts, faces = mesh[0], mesh[1]
        normals = mesh[2] if len(mesh) > 2 else None
        values = mesh[3] if len(mesh) > 3 else None
        return _saddle._mesh_from_arrays(verts, faces, normals, values)
    raise ValueError("mesh: expected a saddle.Mesh or a tuple (verts, faces[, normals[, values]])")


def write_mesh(mesh, path, *, ascii=False, format=None):
    """Write a mesh atomically (PLY, OBJ, STL, OFF by the extension, or `format`).

    `mesh` is a :class:`Mesh` or a tuple ``(verts, faces[, normals[, values]])`` (for instance
    what :func:`marching_cubes` returns; its columns are written as given). Raises OSError when
    the file cannot be written (nothing is left behind), ValueError when the format cannot
    store what the mesh has.
    """
    _as_mesh(mesh)._write(_os.fspath(path), bool(ascii), format)


Mesh.write = lambda self, path, *, ascii=False, format=None: write_mesh(self, path, ascii=ascii, format=format)
Mesh.write.__doc__ = "Write the mesh to `path`; see saddle.write_mesh."
Mesh.__repr__ = lambda self: f"<saddle.Mesh {self.vertex_count} vertices, {self.triangle_count} triangles>"


def read_mesh(path):
    """Read a PLY, OBJ, STL or OFF mesh as a :class:`Mesh`."""
    path = _os.fspath(path)
    if not _os.path.exists(path):
        raise FileNotFoundError(2, "No such file or directory", path)
    return _saddle._read_mesh(path)


def verify(volume, iso, verts, faces=None, *, spacing=None, origin=None, direction=None, order="xyz",
           frame=None, normals="decreasing", geometry=True, self_intersections=True, threads=0, progress=None):
    """Check a mesh against the exact topology of the trilinear isosurface ``F = iso``.

    Parameters
    ----------
    volume : (nz, ny, nx) array or saddle.Volume
    iso : float
    verts : (V, 3) array or Mesh
        Vertex positions (a :class:`Mesh` brings its faces).
    faces : (F, 3) integer array
    spacing, origin, direction
        The frame of the positions, as for :func:`extract`.
    order : {'xyz', 'array'}
        Column order of `verts` (and of `spacing`): saddle's ``(x, y, z)``, or array-axis order
        as :func:`marching_cubes` and scikit-image return them. 'array' reverses the columns
        and the winding, so `normals` keeps its meaning.
    frame : {'world', 'axis-aligned', 'index'}, optional
        Default 'world' ('axis-aligned' for ``order='array'``, where origin and direction are
        not used).
    normals : {'decreasing', 'increasing', 'either', 'descent', 'ascent'}
        Which way right-hand triangle normals must point: toward decreasing values (saddle's
        default), increasing, either (only consistency is checked), or as
        ``marching_cubes(gradient_direction=...)`` winds them (with ``order='array'``).
    geometry, self_intersections : bool
        Run those checks.

    Returns
    -------
    Report
        ``passed``, ``checks`` (each with ``name``, ``passed``, ``summary``, ``tested``,
        ``failed``; also ``report['topology']``), ``offending_cell_count``, ``text()``,
        ``json()``.
    """
    if isinstance(verts, Mesh):
        if faces is not None:
            raise ValueError("verify: a Mesh brings its own faces")
        mesh = verts
        if order != "xyz":
            raise ValueError("verify: a Mesh is in (x, y, z) order")
    else:
        if faces is None:
            raise ValueError("verify: faces are required with a vertex array")
        v = _np.asarray(verts)
        f = _np.asarray(faces)
        if order == "array":
            if v.ndim != 2 or v.shape[1:] != (3,) or f.ndim != 2 or f.shape[1:] != (3,):
                raise ValueError("verify: verts and faces must have shape (V, 3) and (F, 3)")
            v = v[:, ::-1]
            f = f[:, ::-1]
        elif order != "xyz":
            raise ValueError(f"verify: order must be 'xyz' or 'array', not {order!r}")
        mesh = _saddle._mesh_from_arrays(v, f, None, None)
    if normals in ("descent", "ascent"):
        if order != "array":
            raise ValueError("verify: normals='descent'/'ascent' describe marching_cubes output (order='array')")
        # By the right-hand rule marching_cubes' 'descent' faces point toward increasing values
        # in array-axis coordinates (scikit-image's left-hand convention).
        normals = "increasing" if normals == "descent" else "decreasing"
    if order == "array":
        # Reversing both the columns and the winding keeps what the right-hand normals mean.
        if spacing is not None:
            spacing = tuple(_triple(spacing, "spacing")[::-1])
        if frame is None:
            frame = "axis-aligned"
    if frame is None:
        frame = "world"
    iso = float(iso)
    if isinstance(volume, Volume):
        return _saddle._verify_volume(volume, iso, mesh, frame, normals, bool(geometry), bool(self_intersections),
                                      int(threads), progress)
    a = _samples(volume, convert=True)
    return _saddle._verify(
        a, iso, mesh, _triple(spacing if spacing is not None else (1, 1, 1), "spacing"),
        _triple(origin if origin is not None else (0, 0, 0), "origin"), _direction(direction), frame, normals,
        bool(geometry), bool(self_intersections), int(threads), progress)


def retained_working_memory():
    """Bytes of working memory saddle keeps between calls.

    An extraction keeps its working storage besides the mesh (per crossed cell and per
    worker thread) when it returns, and the memory of meshes that were freed, so that the
    next call neither allocates it again nor pays the page faults of fresh memory. What is
    kept is bounded (256 MiB of workspaces, 64 MiB of mesh blocks); a smaller volume after a
    larger one gives most of the larger one's back by itself.

    Returns
    -------
    bytes : int
        The idle working memory held now by every pool of the process (the one-shot calls'
        and each `Extractor`'s) and the store of freed mesh blocks. Memory of calls running
        meanwhile and of meshes still alive is not counted.

    See Also
    --------
    release_working_memory
    """
    return _saddle._retained_working_memory()


def release_working_memory():
    """Return the working memory saddle keeps between calls to the system.

    For a long-running process that is done meshing, or before a memory-hungry step: the
    next call allocates its working memory afresh (a little slower; the meshes are the same
    bit for bit). Calls running meanwhile keep theirs and give it back as usual.

    Returns
    -------
    bytes : int
        The bytes freed: what `retained_working_memory` counted, as far as calls returning
        meanwhile leave it unchanged.

    See Also
    --------
    retained_working_memory
    """
    return _saddle._release_working_memory()
