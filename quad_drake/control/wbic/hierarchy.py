"""The kinematic task hierarchy with null-space projection (Kim et al. 2019; Cheetah's
KinWBC): the contact constraint first, then each task in the null space of those before it.

Task i's command gives
    qddot_i = qddot_i-1 + Jbar_i|pre (xddot_i - Jdot_i v - J_i qddot_i-1),
    Jbar = M^-1 J_pre^T (J_pre M^-1 J_pre^T)^-1  (dynamically consistent), J_pre = J N_i-1,
    N_i = N_i-1 (I - Jbar_i|pre J_i|pre),  qddot_0 = Jbar_c (-Jdot_c v),
and the same recursion with kinematic pseudo-inverses (weight I) gives the position step
delta_q (from the errors) and the velocity qdot_cmd (from the reference velocities). The
inverses are damped (singularity-robust) near singular tasks, e.g. a straight knee.
"""

import numpy as np

from quad_drake.common.compiled import kernel
from quad_drake.common.small_linalg import (
    cholesky,
    cholesky_solve,
    matmul,
    matmul_at,
    matmul_bt,
    matvec_t,
    symmetric_eigen,
)

PIVOT_RATIO = 1e-2
"""Cholesky pivots of a task's Gram matrix spread more than this trigger the eigenvalue
check for a near-singular task (normal A1 states: > 4e-2)."""

PSEUDO_INVERSE_DAMPING = 1e-8
"""The pseudo-inverses invert J W J^T + lambda I with lambda this times the mean of its
diagonal (a regulariser for exactly singular tasks)."""

SINGULARITY_THRESHOLD = 1e-3
"""Near-singular tasks (Gram eigenvalue ratio s_min / s_max below this) are damped, lambda
rising smoothly from 0 at the threshold to threshold * s_max at a singularity (bounds the
joint accelerations and steps near a straight knee)."""


def prioritized_commands(Minv, J_c, J_c_dot_v, tasks):
    """(qddot_cmd, delta_q, qdot_cmd), 18 each, of the tasks (wbic.tasks.Task, in priority
    order) below the contact constraint of the stance feet's rows J_c, J_c-dot v.

    The dynamically consistent recursion (weight M^-1) and the kinematic one (weight I) run
    side by side (projectors N_i and solutions S_i for the two weights, compiled:
    _recursion)."""
    J = np.concatenate([task.J for task in tasks])
    goals = np.empty((J.shape[0], 3))
    goals[:, 0] = np.concatenate([task.xddot - task.J_dot_v for task in tasks])
    goals[:, 1:3] = np.concatenate([task.targets for task in tasks])
    task_ends = np.cumsum([task.J.shape[0] for task in tasks])
    return _recursion(Minv, np.ascontiguousarray(J_c), J_c_dot_v, J, goals, task_ends)


@kernel
def _recursion(Minv, J_c, J_c_dot_v, J_tasks, goals, task_ends):
    """The recursion of the module docstring. J_tasks (K x 18): the tasks' Jacobians stacked,
    task i's rows ending at task_ends[i]; goals (K x 3): per row [xddot - J-dot v, position
    error, reference velocity]. Layer 0 (weight M^-1) carries [qddot, 0], layer 1 (weight I)
    [delta_q, qdot]."""
    nv = Minv.shape[0]
    eye = np.eye(nv)
    weights = (Minv, eye)
    N = np.empty((2, nv, nv))
    S = np.zeros((2, nv, 2))
    for layer in range(2):
        if J_c.shape[0] > 0:
            X = _inverse_transpose(J_c, weights[layer])
            if layer == 0:
                S[0, :, 0] = -matvec_t(X, J_c_dot_v)
            N[layer] = eye - matmul_at(X, J_c)
        else:
            N[layer] = eye
    start = 0
    for index in range(task_ends.size):
        end = task_ends[index]
        J = np.ascontiguousarray(J_tasks[start:end])
        for layer in range(2):
            J_pre = matmul(J, N[layer])
            X = _inverse_transpose(J_pre, weights[layer])
            goal = np.zeros((end - start, 2))
            if layer == 0:
                goal[:, 0] = goals[start:end, 0]
            else:
                goal[:, :] = goals[start:end, 1:3]
            S[layer] = S[layer] + matmul_at(X, goal - matmul(J, S[layer]))
            if index < task_ends.size - 1:
                N[layer] = N[layer] - matmul(matmul_bt(N[layer], X), J_pre)
        start = end
    return S[0, :, 0].copy(), S[1, :, 0].copy(), S[1, :, 1].copy()


@kernel
def _inverse_transpose(J_pre, W):
    """X (k x 18) with X^T = W J^T (J W J^T + lambda I)^-1 for J = J_pre (k x 18) and the
    weight W (18 x 18: M^-1 or I): the damped pseudo-inverse, transposed."""
    JW = matmul(J_pre, W)
    gram = matmul_bt(JW, J_pre)
    k = gram.shape[0]
    damping = (PSEUDO_INVERSE_DAMPING / k) * np.trace(gram) + 1e-14
    for i in range(k):
        gram[i, i] += damping
    # Cholesky (gram = L L^T); pivots (diag^2) spread by more than PIVOT_RATIO, or a
    # failure: maybe near-singular, filtered instead.
    factored, L = cholesky(gram)
    if not factored:
        return _filtered_inverse_transpose(gram, JW)
    pivots = np.diag(L)
    if pivots.min() ** 2 < PIVOT_RATIO * pivots.max() ** 2:
        return _filtered_inverse_transpose(gram, JW)
    return cholesky_solve(L, JW)


@kernel
def _filtered_inverse_transpose(gram, JW):
    """The same in the eigenbasis of gram, with singularity-robust damping: eigenvalues below
    SINGULARITY_THRESHOLD times the largest get damped, up to lambda = threshold * s_max as
    the smallest tends to zero (continuous with the undamped inverse at the threshold)."""
    eigenvalues, vectors = symmetric_eigen(gram)
    eigenvalues = np.maximum(eigenvalues, 0.0)
    largest = max(eigenvalues[-1], 1e-300)
    threshold = SINGULARITY_THRESHOLD
    damping = threshold * largest * max(0.0, 1.0 - eigenvalues[0] / (threshold * largest))
    inverse = 1.0 / (eigenvalues + damping + 1e-300)
    return matmul(vectors * inverse, matmul_at(vectors, JW))
