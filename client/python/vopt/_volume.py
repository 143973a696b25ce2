"""numpy arrays -> PushTimestep's raw layout (little-endian, x fastest)."""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any, Optional, Sequence, Tuple

import numpy as np

from ._errors import invalid

#: numpy dtype -> the wire's DataType name (view_optimiser.proto).
DTYPES = {
    np.dtype(np.uint8): "DATA_TYPE_U8",
    np.dtype(np.uint16): "DATA_TYPE_U16",
    np.dtype(np.int16): "DATA_TYPE_I16",
    np.dtype(np.int32): "DATA_TYPE_I32",
    np.dtype(np.float32): "DATA_TYPE_F32",
    np.dtype(np.float64): "DATA_TYPE_F64",
}
#: The wire's DataType name -> numpy dtype name.
DTYPE_NAMES = {v: k.name for k, v in DTYPES.items()}

_INT32_MAX = 2 ** 31 - 1


@dataclass
class Volume:
    """A timestep ready to send: ``data`` is a 1-D uint8 view (or copy) of
    the array's bytes in x-fastest order."""

    data: np.ndarray
    dtype: str
    dims: Tuple[int, int, int]  # nx, ny, nz
    order: str                  # "C" ([z, y, x]) or "F" ([x, y, z])

    @property
    def nbytes(self) -> int:
        return int(self.data.size)


LAYOUTS = ("zyx", "xyz")


def _stride_layout(array: np.ndarray) -> Optional[str]:
    """A strided view's indexing from its memory order: "zyx" when its
    strides shrink along the axes (as a C array's, or a view of one),
    "xyz" when they grow (a Fortran array's, or a view of one), None when
    neither (axes of one node do not count)."""
    strides = [abs(s) for s, n in zip(array.strides, array.shape) if n > 1]
    if all(a >= b for a, b in zip(strides, strides[1:])):
        return "zyx"
    if all(a <= b for a, b in zip(strides, strides[1:])):
        return "xyz"
    return None


def prepare_volume(array: Any, copy: bool = False, param: str = "array", layout: Optional[str] = None) -> Volume:
    """Checks ``array`` and lays it out for the wire.

    - 3-D, every axis at least 1 and at most 2**31 - 1;
    - dtype uint8, uint16, int16, int32, float32 or float64 (any byte
      order; big-endian data is byte-swapped); any other dtype is refused
      (convert with ``.astype(numpy.float32)`` first);
    - ``layout`` says how the array is indexed, whatever its memory order:
      ``"zyx"`` (``a[k, j, i]`` is node ``(i, j, k)``: numpy's C order) or
      ``"xyz"`` (``a[i, j, k]``: Fortran's); it is copied where its memory
      is not x fastest already (a transposed or strided array);
    - ``layout=None`` reads it from the memory order: C-contiguous is
      ``[z, y, x]``, Fortran-contiguous ``[x, y, z]`` (the same bytes, sent
      as they are), a strided view as the array it was cut from (strides
      shrinking along the axes: ``[z, y, x]``; growing: ``[x, y, z]``);
      strides in neither order are refused: give ``layout``.
    """
    if layout is not None and layout not in LAYOUTS:
        raise invalid("layout", "expected 'zyx' (a[z, y, x], numpy's C order) or 'xyz' (a[x, y, z], Fortran's), "
                      "got %r" % (layout,))
    if not isinstance(array, np.ndarray):
        try:
            array = np.asarray(array)
        except Exception as e:  # noqa: BLE001 - anything numpy refuses
            raise invalid(param, "not convertible to a numpy array (%s)" % e) from None
    if array.ndim != 3:
        raise invalid(param, "must be 3-D ([z, y, x] in C order, or [x, y, z] Fortran-ordered), got %d-D shape %s"
                      % (array.ndim, tuple(array.shape)))
    if any(n < 1 for n in array.shape):
        raise invalid(param, "every axis needs at least one node, got shape %s" % (tuple(array.shape),))
    if any(n > _INT32_MAX for n in array.shape):
        raise invalid(param, "an axis over 2**31 - 1 nodes: shape %s" % (tuple(array.shape),))
    native = array.dtype.newbyteorder("=") if array.dtype.byteorder not in ("=", "|") else array.dtype
    if native not in DTYPES:
        raise invalid(param, "dtype %s not supported: use uint8, uint16, int16, int32, float32 or float64 "
                      "(e.g. array.astype(numpy.float32))" % array.dtype)
    little = native.newbyteorder("<")
    if layout is None:
        if array.flags.c_contiguous:
            layout = "zyx"
        elif array.flags.f_contiguous:
            layout = "xyz"
        else:
            layout = _stride_layout(array)
            if layout is None:
                raise invalid(param, "a view whose strides %s are in neither C order ([z, y, x]) nor Fortran order "
                              "([x, y, z]): say how it is indexed with layout='zyx' or layout='xyz'"
                              % (tuple(array.strides),))
    # The array's axes as (z, y, x): x must be the fastest in memory.
    zyx = array if layout == "zyx" else array.transpose(2, 1, 0)
    nz, ny, nx = zyx.shape
    if not zyx.flags.c_contiguous:
        zyx = np.ascontiguousarray(zyx, dtype=little)  # the copy in wire order (big-endian swapped too)
        copy = False
    if zyx.dtype != little:
        zyx = zyx.astype(little)  # C-contiguous already: a copy in the same order
        copy = False
    elif copy:
        zyx = zyx.copy()
    flat = zyx.reshape(-1)  # a view: memory order is x fastest
    return Volume(data=flat.view(np.uint8), dtype=DTYPES[native], dims=(nx, ny, nz),
                  order="C" if layout == "zyx" else "F")


def vec3(value: Any, param: str, positive: bool = False) -> Tuple[float, float, float]:
    """Three finite floats (positive ones with ``positive``)."""
    try:
        items = [float(v) for v in value]
    except (TypeError, ValueError):
        raise invalid(param, "expected three numbers (x, y, z), got %r" % (value,)) from None
    if len(items) != 3:
        raise invalid(param, "expected three numbers (x, y, z), got %d" % len(items))
    for v in items:
        if not math.isfinite(v):
            raise invalid(param, "must be finite, got %r" % (tuple(items),))
        if positive and v <= 0:
            raise invalid(param, "must be positive, got %r" % (tuple(items),))
    return items[0], items[1], items[2]


def integer(value: Any, param: str, lo: Optional[int] = None, hi: Optional[int] = None) -> int:
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise invalid(param, "expected an integer, got %r" % (value,))
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise invalid(param, "%d out of range [%s, %s]" % (v, lo, hi))
    return v


def number(value: Any, param: str) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise invalid(param, "expected a number, got %r" % (value,))
    v = float(value)
    if not math.isfinite(v):
        raise invalid(param, "must be finite, got %r" % (v,))
    return v


def boolean(value: Any, param: str) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise invalid(param, "expected True or False, got %r" % (value,))
    return bool(value)


def name(value: Any, param: str) -> str:
    if not isinstance(value, str) or not value:
        raise invalid(param, "expected a non-empty string, got %r" % (value,))
    return value


def sequence(value: Any, param: str) -> Sequence[Any]:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise invalid(param, "expected a sequence, got %r" % (value,))
    return value
