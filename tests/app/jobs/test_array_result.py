"""Array results as NPZ: a round trip keeps every value, chunks join row-wise in order, and
chunks that disagree are refused."""

from __future__ import annotations

import numpy as np
import pytest

from app.jobs.array_result import arrays_of_npz, joined_arrays, npz_bytes


def _chunk(start: int, rows: int) -> dict[str, np.ndarray]:
    index = np.arange(start, start + rows)
    return {
        "tendons": np.sin(index)[:, None, None] * np.ones((rows, 3, 3)),
        "status": np.array(["converged" if i % 3 else "unreachable" for i in index]),
        "position_error": np.where(index == 4, np.inf, index * 1e-6),
        "method": np.array("cost3"),
    }


def test_npz_keeps_values_strings_and_non_finite_numbers() -> None:
    chunk = _chunk(0, 7)
    back = arrays_of_npz(npz_bytes(chunk))
    assert list(back) == list(chunk)
    for name, array in chunk.items():
        assert back[name].dtype == array.dtype and np.array_equal(back[name], array)


def test_chunks_join_row_wise_in_order_with_their_shared_scalars() -> None:
    parts = [arrays_of_npz(npz_bytes(_chunk(0, 5))), arrays_of_npz(npz_bytes(_chunk(5, 3)))]
    joined = joined_arrays(parts)
    whole = _chunk(0, 8)
    assert joined["tendons"].shape == (8, 3, 3)
    for name in whole:
        assert np.array_equal(joined[name], whole[name]), name


def test_chunks_with_different_arrays_are_refused() -> None:
    partial = {k: v for k, v in _chunk(3, 2).items() if k != "status"}
    with pytest.raises(ValueError, match="different arrays"):
        joined_arrays([_chunk(0, 3), partial])
