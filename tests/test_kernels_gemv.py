"""The filters' small matrix-vector product (estimation.kernels._gemv: a plain compiled loop, no
BLAS call) against numpy on random cases of the shapes the filters use."""

import numpy as np
import pytest

from turbotrack.estimation.kernels import _gemv, _mat


@pytest.mark.parametrize("shape", [(1, 1), (1, 6), (4, 4), (6, 4), (4, 6), (2, 2), (8, 3)])
def test_gemv_equals_numpy(shape):
    rng = np.random.default_rng(sum(shape))
    for _ in range(20):
        A = rng.normal(size=shape) * 10.0 ** rng.integers(-6, 3)
        x = rng.normal(size=shape[1])
        out = np.full(shape[0], np.nan)
        _gemv(A, x, out)
        assert np.allclose(out, A @ x, rtol=1e-14, atol=1e-14 * np.abs(A).sum())


def test_gemv_on_views_of_the_parameters():
    """As the filters call it: a row-major block of EP (_mat) on a slice of the state, into a
    slice of the scratch; nothing outside the output slice written."""
    rng = np.random.default_rng(7)
    EP = rng.normal(size=40)
    ES = rng.normal(size=30)
    before = ES.copy()
    _gemv(_mat(EP, 5, 4, 6), ES[2:8], ES[20:24])
    expect = EP[5:29].reshape(4, 6) @ before[2:8]
    assert np.allclose(ES[20:24], expect, rtol=1e-14, atol=1e-14)
    assert np.array_equal(np.delete(ES, range(20, 24)), np.delete(before, range(20, 24)))
