"""The compiled kernels' dense linear algebra against numpy's."""

import unittest

import numpy as np
from numpy.testing import assert_allclose

from quad_drake.common import small_linalg


class SmallLinalgTest(unittest.TestCase):
    def test_against_numpy(self):
        rng = np.random.default_rng(0)
        for k in (1, 3, 6, 12, 28):
            with self.subTest(k=k):
                a = rng.normal(size=(k, 18))
                b = rng.normal(size=(18, 5))
                c = rng.normal(size=(7, 18))
                d = rng.normal(size=(k, 4))
                x, y = rng.normal(size=18), rng.normal(size=k)
                assert_allclose(small_linalg.matmul(a, b), a @ b, atol=1e-12)
                assert_allclose(small_linalg.matmul_at(a, d), a.T @ d, atol=1e-12)
                assert_allclose(small_linalg.matmul_bt(a, c), a @ c.T, atol=1e-12)
                assert_allclose(small_linalg.matvec(a, x), a @ x, atol=1e-12)
                assert_allclose(small_linalg.matvec_t(a, y), a.T @ y, atol=1e-12)
                spd = a @ a.T + np.eye(k)
                factored, L = small_linalg.cholesky(spd)
                self.assertTrue(factored)
                assert_allclose(L @ L.T, spd, atol=1e-10)
                rhs = rng.normal(size=(k, 18))
                assert_allclose(
                    small_linalg.cholesky_solve(L, rhs), np.linalg.solve(spd, rhs), atol=1e-9
                )
                eigenvalues, vectors = small_linalg.symmetric_eigen(spd)
                assert_allclose(eigenvalues, np.linalg.eigvalsh(spd), rtol=1e-12, atol=1e-12)
                assert_allclose((vectors * eigenvalues) @ vectors.T, spd, atol=1e-10)

    def test_cholesky_refuses_an_indefinite_matrix(self):
        factored, _ = small_linalg.cholesky(np.diag([1.0, -1.0, 2.0]))
        self.assertFalse(factored)

    def test_eigen_of_a_singular_matrix(self):
        v = np.array([[1.0, 2.0, 2.0]]) / 3.0
        eigenvalues, _ = small_linalg.symmetric_eigen(4.0 * v.T @ v)
        assert_allclose(eigenvalues, [0.0, 0.0, 4.0], atol=1e-12)
