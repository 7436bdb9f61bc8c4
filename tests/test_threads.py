"""Small linear algebra runs on one BLAS thread (issue 14, item 16)."""

import threading

import numpy as np
import pytest
from threadpoolctl import threadpool_info

import inputshaping as ish
from inputshaping import _threads

# what these tests claim depends on BLAS having more than one thread to hold back
pytestmark = pytest.mark.blas_threads


def blas_threads():
    return {lib["num_threads"] for lib in threadpool_info() if lib["user_api"] == "blas"}


def test_small_products_hold_blas_to_one_thread():
    before = blas_threads()
    with _threads.small_blas(1000):
        assert blas_threads() <= {1}
    assert blas_threads() == before
    with _threads.small_blas(_threads.SMALL + 1):
        assert blas_threads() == before


def test_residual_vibration_is_the_same_on_one_thread():
    s = ish.cv(3.0, 0.02, humps=4)
    f = np.linspace(0.0, 9.0, 3001)
    with _threads.small_blas(1):
        one = ish.residual_vibration(s, f, 0.02)
    np.testing.assert_allclose(ish.residual_vibration(s, f, 0.02), one, rtol=0, atol=1e-15)


def test_one_thread_holds_until_the_last_holder_leaves():
    before = blas_threads()
    seen = []

    def hold():
        with _threads.one_blas_thread():
            seen.append(blas_threads())

    with _threads.one_blas_thread():
        t = threading.Thread(target=hold)
        t.start()
        t.join()
        assert seen == [{1}]
        assert blas_threads() <= {1}        # the thread left; this holder still holds it
        with _threads.small_blas(10):
            assert blas_threads() <= {1}
        assert blas_threads() <= {1}
    assert blas_threads() == before
