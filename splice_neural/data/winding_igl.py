"""libigl's fast winding number as an optional engine for :mod:`.occupancy`.

libigl (``pip install libigl``, module ``igl``) implements the same method as
:func:`~.winding.winding_numbers` (Barill et al. 2018: a tree over the triangles with
multipole expansions of far nodes) in C++. On the cache's 64³ grids it gave the same
inside/outside answer in every cell, 3.6-4x faster on real PartNet chairs than our
NumPy traversal (``benchmarks/winding.py``, ``docs/data/winding_benchmark.json``), so
the occupancy code uses it whenever it is importable. It stays optional: without it
the NumPy engine gives the same records, only slower.
"""

from __future__ import annotations

import importlib
import importlib.util
from typing import Any, Literal

import numpy as np

from splice_core.errors import InvalidValueError, MissingDependencyError

#: Which winding-number implementation answers: ``"auto"`` (libigl when importable),
#: ``"numpy"`` (:func:`~.winding.winding_numbers`) or ``"igl"`` (libigl, required).
WindingEngine = Literal["auto", "numpy", "igl"]
WINDING_ENGINES = ("auto", "numpy", "igl")


def igl_available() -> bool:
    """Whether libigl's Python module can be imported (without importing it)."""
    try:
        return importlib.util.find_spec("igl") is not None
    except (ImportError, ValueError):
        return False


def resolve_engine(engine: str) -> str:
    """The engine ``engine`` stands for: ``"numpy"`` or ``"igl"``.

    Raises:
        InvalidValueError: an unknown name.
        MissingDependencyError: ``"igl"`` asked for and libigl is not installed.
    """
    if engine not in WINDING_ENGINES:
        raise InvalidValueError(f"winding engine must be one of {list(WINDING_ENGINES)}, got {engine!r}")
    if engine == "auto":
        return "igl" if igl_available() else "numpy"
    if engine == "igl" and not igl_available():
        raise MissingDependencyError("the igl winding engine needs libigl, which is not installed: pip install libigl")
    return engine


def _fast_function(igl: Any) -> Any:
    # libigl 2.6 renamed the triangle-soup overload; 2.5 calls it ..._for_meshes.
    for name in ("fast_winding_number", "fast_winding_number_for_meshes"):
        function = getattr(igl, name, None)
        if function is not None:
            return function
    raise MissingDependencyError("this libigl has no fast winding number; pip install 'libigl>=2.5'")


def igl_winding_numbers(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) float64 generalized winding numbers of the soup at (N, 3) ``points``, by libigl.

    Args:
        vertices: (V, 3) float; faces: (F, 3) int, oriented as the caller wants them
            (no repair here); points: (N, 3) float.
    """
    return _call_igl(_fast_function, vertices, faces, points)


def igl_winding_numbers_exact(vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) float64 exact winding numbers (the plain sum over triangles, in C++), by libigl."""
    return _call_igl(lambda igl: igl.winding_number, vertices, faces, points)


def _call_igl(pick: Any, vertices: np.ndarray, faces: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(N,) float64 from the libigl function ``pick(igl)`` on contiguous float64/int64 copies."""
    points = np.ascontiguousarray(points, dtype=np.float64)
    if len(faces) == 0 or len(points) == 0:
        return np.zeros(len(points))
    igl = importlib.import_module("igl")
    vertices = np.ascontiguousarray(vertices, dtype=np.float64)
    faces = np.ascontiguousarray(faces, dtype=np.int64)
    return np.asarray(pick(igl)(vertices, faces, points), dtype=np.float64).reshape(-1)
