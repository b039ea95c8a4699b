"""HDF5 attributes in and out: texts stored where libhdf5 checks them.

h5py stores a ``str`` attribute as a variable-length string, whose bytes live in the
file's global heap: the one part of the 1.10 format (``layout.LIBVER``) without a
checksum, where damaged bytes send libhdf5 into a loop that Python cannot end. A text
is therefore stored as fixed-length UTF-8, inside the object header or the attribute
heap, both checksummed; :func:`py_value` reads either kind back as ``str``.
"""

from __future__ import annotations

from collections.abc import Mapping

import h5py
import numpy as np


def storable(value):
    """``value`` as an attribute outside the global heap (texts and lists of texts as
    fixed-length UTF-8; anything else as given)."""
    texts = [value] if isinstance(value, str) else value
    if not (isinstance(texts, list | tuple) and texts and all(isinstance(v, str)
                                                             for v in texts)):
        return value
    encoded = [v.encode() for v in texts]
    dtype = h5py.string_dtype("utf-8", max(1, *map(len, encoded)))
    return np.array(encoded[0] if isinstance(value, str) else encoded, dtype=dtype)


def set_attributes(obj: h5py.HLObject, values: Mapping) -> None:
    """Set every attribute of ``values`` on ``obj`` through :func:`storable`."""
    for key, value in values.items():
        obj.attrs[key] = storable(value)


def py_value(value):
    """An HDF5 attribute as a plain Python value (str, int, float, list)."""
    if isinstance(value, bytes):
        return value.decode(errors="replace")
    if isinstance(value, np.ndarray):
        return [py_value(v) for v in value.tolist()] if value.ndim else py_value(value[()])
    if isinstance(value, np.generic):
        return value.item()
    return value
