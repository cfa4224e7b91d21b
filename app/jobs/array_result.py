"""Results kept as named arrays: the chunks of an :class:`~app.jobs.kind.ArrayJobKind` return
them, and they travel to the runner and are stored as NPZ bytes instead of JSON text.

Every array has one row per item (target, sample) along axis 0; a 0-d array (e.g. the IK method)
is the same for every chunk. The job's result is its chunks' arrays (as the kind's
:attr:`~app.jobs.kind.ArrayJobKind.result_arrays` shows them) joined row-wise: its ``npz``
export, and its JSON view, made from them when asked for.
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

NPZ_MEDIA_TYPE = "application/octet-stream"
"""The media type an NPZ result is served with."""

Arrays = Mapping[str, NDArray[np.generic]]


def npz_bytes(arrays: Arrays) -> bytes:
    """``arrays`` as an uncompressed NPZ file (no pickled objects)."""
    out = io.BytesIO()
    np.savez(out, allow_pickle=False, **arrays)
    return out.getvalue()


def arrays_of_npz(data: bytes) -> dict[str, NDArray[np.generic]]:
    """The arrays of NPZ bytes, in memory (object arrays are refused)."""
    with np.load(io.BytesIO(data), allow_pickle=False) as npz:
        return {name: npz[name] for name in npz.files}


def joined_arrays(parts: Sequence[Arrays]) -> dict[str, NDArray[np.generic]]:
    """The parts' arrays joined row-wise (0-d arrays from the first part).

    Raises:
        ValueError: the parts do not hold the same array names.
    """
    names = list(parts[0])
    if any(list(p) != names for p in parts):
        raise ValueError("chunk results hold different arrays")
    return {
        name: parts[0][name]
        if parts[0][name].ndim == 0
        else np.concatenate([p[name] for p in parts])
        for name in names
    }
