"""Dexterity from the position Jacobian's Gram matrix: the closed form against numpy's SVD."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidInput
from core.kinematics import smallest_singular_values


def test_the_closed_form_matches_numpy_on_near_singular_matrices() -> None:
    rng = np.random.default_rng(0)
    J = rng.normal(size=(500, 3, 9))
    J[:100, 2] = J[:100, 1] * (1 + 1e-6)  # nearly rank 2
    J[100:110] = 0.0  # zero
    G = J @ J.transpose(0, 2, 1)
    upper = G[:, [0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2]]
    expected = np.linalg.svd(J, compute_uv=False).min(axis=1)
    assert np.allclose(smallest_singular_values(upper), expected, atol=1e-6)


def test_a_gram_of_the_wrong_shape_names_gram() -> None:
    with pytest.raises(InvalidInput) as info:
        smallest_singular_values(np.zeros((4, 5)))
    assert info.value.field == "gram"
