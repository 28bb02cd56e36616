"""Dense linear algebra for the compiled kernels' small matrices (at most 28 x 28), as plain
loops: at these sizes they run as fast as numba's BLAS/LAPACK bindings or faster (the Kalman
step 25-32 us against 31-58 us), with no LAPACK call inside a kernel."""

import numpy as np

from quad_drake.common.compiled import kernel

JACOBI_SWEEPS = 50
"""Upper bound on the cyclic Jacobi sweeps of symmetric_eigen (it converges in < 10)."""


@kernel
def matmul(a, b):
    """a @ b (n x k, k x m)."""
    n, k = a.shape
    m = b.shape[1]
    out = np.zeros((n, m))
    for i in range(n):
        for p in range(k):
            factor = a[i, p]
            if factor != 0.0:
                for j in range(m):
                    out[i, j] += factor * b[p, j]
    return out


@kernel
def matmul_at(a, b):
    """a^T @ b (a: k x n, b: k x m)."""
    k, n = a.shape
    m = b.shape[1]
    out = np.zeros((n, m))
    for p in range(k):
        for i in range(n):
            factor = a[p, i]
            if factor != 0.0:
                for j in range(m):
                    out[i, j] += factor * b[p, j]
    return out


@kernel
def matmul_bt(a, b):
    """a @ b^T (a: n x k, b: m x k)."""
    n, k = a.shape
    m = b.shape[0]
    out = np.empty((n, m))
    for i in range(n):
        for j in range(m):
            total = 0.0
            for p in range(k):
                total += a[i, p] * b[j, p]
            out[i, j] = total
    return out


@kernel
def matvec(a, x):
    """a @ x (n x k, k)."""
    n, k = a.shape
    out = np.zeros(n)
    for i in range(n):
        total = 0.0
        for p in range(k):
            total += a[i, p] * x[p]
        out[i] = total
    return out


@kernel
def matvec_t(a, x):
    """a^T @ x (a: k x n, x: k)."""
    k, n = a.shape
    out = np.zeros(n)
    for p in range(k):
        factor = x[p]
        for i in range(n):
            out[i] += a[p, i] * factor
    return out


@kernel
def cholesky(a):
    """(ok, L): a = L L^T for a symmetric positive definite a (k x k); ok false (L partial)
    when a pivot is not positive."""
    k = a.shape[0]
    L = np.zeros((k, k))
    for j in range(k):
        pivot = a[j, j]
        for p in range(j):
            pivot -= L[j, p] * L[j, p]
        if not pivot > 0.0:
            return False, L
        L[j, j] = np.sqrt(pivot)
        for i in range(j + 1, k):
            total = a[i, j]
            for p in range(j):
                total -= L[i, p] * L[j, p]
            L[i, j] = total / L[j, j]
    return True, L


@kernel
def cholesky_solve(L, b):
    """x with L L^T x = b (L: k x k lower triangular from cholesky, b: k x m)."""
    k, m = b.shape
    x = b.copy()
    for i in range(k):
        for p in range(i):
            factor = L[i, p]
            for j in range(m):
                x[i, j] -= factor * x[p, j]
        for j in range(m):
            x[i, j] /= L[i, i]
    for i in range(k - 1, -1, -1):
        for p in range(i + 1, k):
            factor = L[p, i]
            for j in range(m):
                x[i, j] -= factor * x[p, j]
        for j in range(m):
            x[i, j] /= L[i, i]
    return x


@kernel
def symmetric_eigen(a):
    """(eigenvalues ascending (k), eigenvectors (k x k, columns)) of a symmetric a, by cyclic
    Jacobi rotations (to machine precision)."""
    k = a.shape[0]
    a = a.copy()
    vectors = np.eye(k)
    for _ in range(JACOBI_SWEEPS):
        off = 0.0
        scale = 0.0
        for i in range(k):
            scale += a[i, i] * a[i, i]
            for j in range(i + 1, k):
                off += a[i, j] * a[i, j]
        if off <= 1e-30 * scale or off == 0.0:
            break
        for p in range(k - 1):
            for q in range(p + 1, k):
                if a[p, q] == 0.0:
                    continue
                theta = (a[q, q] - a[p, p]) / (2.0 * a[p, q])
                t = np.sign(theta) / (abs(theta) + np.sqrt(theta * theta + 1.0))
                if theta == 0.0:
                    t = 1.0
                c = 1.0 / np.sqrt(t * t + 1.0)
                s = t * c
                for r in range(k):
                    arp, arq = a[r, p], a[r, q]
                    a[r, p] = c * arp - s * arq
                    a[r, q] = s * arp + c * arq
                for r in range(k):
                    apr, aqr = a[p, r], a[q, r]
                    a[p, r] = c * apr - s * aqr
                    a[q, r] = s * apr + c * aqr
                for r in range(k):
                    vrp, vrq = vectors[r, p], vectors[r, q]
                    vectors[r, p] = c * vrp - s * vrq
                    vectors[r, q] = s * vrp + c * vrq
    # Ascending, by selection (k is small; np.argsort's quicksort costs seconds to compile).
    eigenvalues = np.empty(k)
    for i in range(k):
        eigenvalues[i] = a[i, i]
    for i in range(k):
        smallest = i
        for j in range(i + 1, k):
            if eigenvalues[j] < eigenvalues[smallest]:
                smallest = j
        if smallest != i:
            eigenvalues[i], eigenvalues[smallest] = eigenvalues[smallest], eigenvalues[i]
            for r in range(k):
                vectors[r, i], vectors[r, smallest] = vectors[r, smallest], vectors[r, i]
    return eigenvalues, vectors
