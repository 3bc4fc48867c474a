"""Read-only values a strategy cannot turn writable, and the per-process store that shares them.

An array made by ``readonly`` lives in an immutable ``bytes`` buffer: ``setflags(write=True)``
raises, and no other object holds a writable reference to its memory. ``seal`` turns the
derived structures of an arena (arrays, sparse matrices, tuples of them) into such values
once; ``view`` gives each holder objects of its own over the same memory, so that even
reassigning an array's ``shape`` or a sparse matrix's ``data`` changes only the holder's copy.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Any

import numpy as np
import scipy.sparse as sp

_STORE: dict[Hashable, Any] = {}


def readonly(array: Any) -> np.ndarray:
    """A copy of ``array`` backed by an immutable buffer (writing to it is impossible)."""
    src = np.ascontiguousarray(array)
    if src.dtype == object:
        raise TypeError("object arrays cannot be sealed")
    out = np.frombuffer(src.tobytes(), dtype=src.dtype)
    return out.reshape(src.shape)


def _is_sealed(array: np.ndarray) -> bool:
    base: object = array
    while isinstance(base, np.ndarray):
        base = base.base
    return isinstance(base, bytes)


def seal(value: Any) -> Any:
    """``value`` with every array (also inside sparse matrices and tuples) made read-only for
    good; other objects are returned as they are."""
    if isinstance(value, np.ndarray):
        return value if _is_sealed(value) else readonly(value)
    if sp.issparse(value) and value.format == "csr":
        m = value.copy()
        m.sum_duplicates()
        m.sort_indices()
        return _canonical_csr(readonly(m.data), readonly(m.indices), readonly(m.indptr),
                              m.shape)
    if isinstance(value, tuple) and not hasattr(value, "_fields"):
        return tuple(seal(v) for v in value)
    return value


def view(value: Any) -> Any:
    """Objects of the caller's own over a sealed value's memory (nothing is copied)."""
    if isinstance(value, np.ndarray):
        return value.view()
    if sp.issparse(value) and value.format == "csr":
        return _canonical_csr(value.data.view(), value.indices.view(), value.indptr.view(),
                              value.shape)
    if isinstance(value, tuple) and not hasattr(value, "_fields"):
        return tuple(view(v) for v in value)
    return value


def _canonical_csr(data: np.ndarray, indices: np.ndarray, indptr: np.ndarray,
                   shape: tuple[int, int]) -> sp.csr_matrix:
    """A CSR matrix over the given arrays, marked sorted and canonical (so that scipy never
    sorts them in place: they are read-only)."""
    out = sp.csr_matrix((data, indices, indptr), shape=shape, copy=False)
    out.has_sorted_indices = True
    out.has_canonical_format = True
    return out


def shared(key: Hashable, build: Callable[[], Any]) -> Any:
    """``seal(build())`` computed once per key in this process."""
    if key not in _STORE:
        _STORE[key] = seal(build())
    return _STORE[key]
