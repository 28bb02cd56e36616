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
from scipy.linalg import lapack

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
    side by side as the two layers of stacked arrays: projectors N (2 x 18 x 18) and
    solutions S (2 x 18 x 2), S[0] = [qddot, 0], S[1] = [delta_q, qdot]."""
    nv = Minv.shape[0]
    eye = np.eye(nv)
    weights = np.empty((2, nv, nv))
    weights[0] = Minv
    weights[1] = eye
    S = np.zeros((2, nv, 2))
    if J_c.shape[0]:
        X = _inverse_transposes(np.broadcast_to(J_c, (2,) + J_c.shape), weights)
        S[0, :, 0] = X[0].T @ -J_c_dot_v
        N = eye - X.transpose(0, 2, 1) @ J_c
    else:
        N = np.broadcast_to(eye, (2, nv, nv))
    last = len(tasks) - 1
    for index, task in enumerate(tasks):
        J = task.J
        J_pre = J @ N
        X = _inverse_transposes(J_pre, weights)
        goal = np.zeros((2, J.shape[0], 2))
        goal[0, :, 0] = task.xddot - task.J_dot_v
        goal[1] = task.targets
        S = S + X.transpose(0, 2, 1) @ (goal - J @ S)
        if index < last:
            N = N - (N @ X.transpose(0, 2, 1)) @ J_pre
    return S[0, :, 0], S[1, :, 0], S[1, :, 1]


def _inverse_transposes(J_pre, weights):
    """X (2 x k x 18) with X[i]^T = W_i J_i^T (J_i W_i J_i^T + lambda_i I)^-1, for the pair
    J_pre (2 x k x 18) and weights (2 x 18 x 18: M^-1, I): the dynamically consistent and
    the kinematic damped pseudo-inverses, transposed."""
    JW = J_pre @ weights
    gram = JW @ J_pre.transpose(0, 2, 1)
    k = gram.shape[1]
    diagonal = gram.reshape(2, k * k)[:, :: k + 1]
    diagonal += (PSEUDO_INVERSE_DAMPING / k) * diagonal.sum(axis=1, keepdims=True) + 1e-14
    X = np.empty_like(JW)
    for i in range(2):
        factor, X[i], info = lapack.dposv(gram[i], JW[i])
        # Cholesky pivots (diag^2) spread by more than PIVOT_RATIO: maybe near-singular.
        pivots = factor.diagonal()
        if info != 0 or pivots.min() ** 2 < PIVOT_RATIO * pivots.max() ** 2:
            X[i] = _filtered_inverse_transpose(gram[i], JW[i])
    return X


def _filtered_inverse_transpose(gram, JW):
    """The same in the eigenbasis of gram, with singularity-robust damping: eigenvalues below
    SINGULARITY_THRESHOLD times the largest get damped, up to lambda = threshold * s_max as
    the smallest tends to zero (continuous with the undamped inverse at the threshold)."""
    eigenvalues, vectors = np.linalg.eigh(gram)
    eigenvalues = np.maximum(eigenvalues, 0.0)
    largest = max(float(eigenvalues[-1]), 1e-300)
    threshold = SINGULARITY_THRESHOLD
    damping = threshold * largest * max(0.0, 1.0 - float(eigenvalues[0]) / (threshold * largest))
    inverse = 1.0 / (eigenvalues + damping + 1e-300)
    return (vectors * inverse) @ (vectors.T @ JW)
