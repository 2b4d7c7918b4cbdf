# Type stubs for the saddle package (docstrings live in __init__.py).
from os import PathLike
from typing import Any, Callable, Iterable, Literal, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Triple = Sequence[float]
_Progress = Optional[Callable[[float], Any]]
_Method = Literal["saddle", "greedy", "mc"]
_Frame = Literal["world", "axis-aligned", "index"]
_Path = Union[str, PathLike[str]]

class Cancelled(RuntimeError): ...

class Check:
    name: str
    passed: bool
    summary: str
    tested: int
    failed: int
    def __bool__(self) -> bool: ...

class Report:
    passed: bool
    checks: list[Check]
    offending_cell_count: int
    intersecting_pair_count: int
    input_vertices: int
    input_triangles: int
    welded_vertices: int
    crossed_cells: int
    crossed_edges: int
    seconds: float
    offending_cells: list[dict[str, Any]]
    def __getitem__(self, name: str) -> Check: ...
    def __contains__(self, name: str) -> bool: ...
    def __bool__(self) -> bool: ...
    def text(self) -> str: ...
    def json(self) -> str: ...

class Mesh:
    vertices: npt.NDArray[np.float32]
    faces: npt.NDArray[np.uint32]
    normals: Optional[npt.NDArray[np.float32]]
    values: Optional[npt.NDArray[np.float32]]
    vertex_count: int
    triangle_count: int
    stats: dict[str, float]
    def write(self, path: _Path, *, ascii: bool = ..., format: Optional[str] = ...) -> None: ...

class Volume:
    samples: np.ndarray
    spacing: Tuple[float, float, float]
    origin: Tuple[float, float, float]
    direction: npt.NDArray[np.float64]
    dims: Tuple[int, int, int]
    format: str
    space: str
    notes: str

def marching_cubes(
    volume: npt.ArrayLike,
    level: Optional[float] = ...,
    *,
    spacing: _Triple = ...,
    gradient_direction: Literal["descent", "ascent"] = ...,
    step_size: int = ...,
    allow_degenerate: bool = ...,
    method: Literal["saddle", "lewiner", "lorensen", "greedy", "mc"] = ...,
    mask: Optional[npt.ArrayLike] = ...,
    threads: int = ...,
) -> Tuple[np.ndarray, np.ndarray, npt.NDArray[np.float32], npt.NDArray[np.float32]]: ...

def extract(
    volume: Union[npt.ArrayLike, Volume],
    iso: float,
    *,
    spacing: Optional[_Triple] = ...,
    origin: Optional[_Triple] = ...,
    direction: Optional[npt.ArrayLike] = ...,
    method: _Method = ...,
    normals: bool = ...,
    values: bool = ...,
    flip: bool = ...,
    frame: _Frame = ...,
    threads: int = ...,
    progress: _Progress = ...,
    closed: bool = ...,
    smooth: int = ...,
    interpolant: Literal["trilinear", "smoothstep"] = ...,
) -> Mesh: ...

class Extractor:
    volume: Union[np.ndarray, Volume]
    def __init__(
        self,
        volume: Union[npt.ArrayLike, Volume],
        *,
        spacing: Optional[_Triple] = ...,
        origin: Optional[_Triple] = ...,
        direction: Optional[npt.ArrayLike] = ...,
        threads: int = ...,
        progress: _Progress = ...,
    ) -> None: ...
    def extract(
        self,
        iso: float,
        *,
        method: _Method = ...,
        normals: bool = ...,
        values: bool = ...,
        flip: bool = ...,
        frame: _Frame = ...,
        threads: int = ...,
        progress: _Progress = ...,
        closed: bool = ...,
        smooth: int = ...,
        interpolant: Literal["trilinear", "smoothstep"] = ...,
    ) -> Mesh: ...

def read_volume(
    path: _Path,
    *,
    dims: Optional[Iterable[int]] = ...,
    dtype: Optional[Union[str, npt.DTypeLike]] = ...,
    endian: Optional[Literal["little", "big"]] = ...,
    header_skip: Optional[int] = ...,
    spacing: Optional[_Triple] = ...,
    origin: Optional[_Triple] = ...,
) -> Volume: ...

def read_mesh(path: _Path) -> Mesh: ...

def write_mesh(
    mesh: Union[Mesh, Tuple[npt.ArrayLike, ...]],
    path: _Path,
    *,
    ascii: bool = ...,
    format: Optional[str] = ...,
) -> None: ...

def verify(
    volume: Union[npt.ArrayLike, Volume],
    iso: float,
    verts: Union[npt.ArrayLike, Mesh],
    faces: Optional[npt.ArrayLike] = ...,
    *,
    spacing: Optional[_Triple] = ...,
    origin: Optional[_Triple] = ...,
    direction: Optional[npt.ArrayLike] = ...,
    order: Literal["xyz", "array"] = ...,
    frame: Optional[_Frame] = ...,
    normals: Literal["decreasing", "increasing", "either", "descent", "ascent"] = ...,
    geometry: bool = ...,
    self_intersections: bool = ...,
    threads: int = ...,
    progress: _Progress = ...,
) -> Report: ...

def retained_working_memory() -> int: ...
def release_working_memory() -> int: ...
