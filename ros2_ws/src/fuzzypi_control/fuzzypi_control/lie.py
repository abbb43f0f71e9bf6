"""Lie-group helpers of the product-of-exponentials kinematics (paper section 2.1-2.2), ROS-free.

One formula each, named after Modern Robotics (Lynch & Park) so that they read against the book
and against its reference package ``modern_robotics`` (the tests compare them), for 4x4 / 6-vector
arguments:

* ``VecToso3``, ``VecTose3``: the hat maps of eq. 1 (3-vector -> so(3), twist -> se(3));
* ``MatrixExp3``, ``MatrixExp6``: closed-form (Rodrigues) exponentials of eq. 1, never ``expm``;
* ``TransInv``, ``Adjoint``: rigid-transform inverse and the adjoint of eq. 4;
* ``FKinSpace``: forward kinematics, eq. 1, with the home pose of eq. 2 and the screws of eq. 3;
* ``JacobianSpace``: the spatial Jacobian, eq. 4; ``JacobianBody``: the same in the tool frame.

Twists are in Modern Robotics' order ``[angular; linear]`` (``[w; v]``). The arm model built on
these (:class:`fuzzypi_control.kinematics.ArmKinematics`) computes the same formulas in one pass
for a control loop; the ROS order ``[linear; angular]`` appears only there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    'Adjoint',
    'FKinSpace',
    'JacobianBody',
    'JacobianSpace',
    'MatrixExp3',
    'MatrixExp6',
    'TransInv',
    'VecTose3',
    'VecToso3',
]

_ZERO_ANGLE = 1e-12  # below this |theta| an exponential is the identity to double precision


def VecToso3(w: np.ndarray) -> np.ndarray:
    """Skew-symmetric 3x3 matrix ``w^`` of a 3-vector (the hat map of eq. 1), ``w^ x = w x x``."""
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def MatrixExp3(w: np.ndarray, theta: float) -> np.ndarray:
    """Rotation ``exp(w^ theta)`` about the unit axis ``w`` (Rodrigues' formula), 3x3."""
    K = VecToso3(w)
    return np.eye(3) + math.sin(theta) * K + (1.0 - math.cos(theta)) * (K @ K)


def VecTose3(S: np.ndarray) -> np.ndarray:
    """4x4 matrix ``xi^`` of a twist ``S = [w; v]`` (Modern Robotics order)."""
    T = np.zeros((4, 4))
    T[:3, :3] = VecToso3(S[:3])
    T[:3, 3] = S[3:]
    return T


def MatrixExp6(S: np.ndarray, theta: float) -> np.ndarray:
    """``exp(xi^ theta)`` for a unit screw ``S = [w; v]`` (|w| = 1, or w = 0 and |v| = 1), 4x4.

    Closed form (Murray, Li & Sastry eq. 2.36; Modern Robotics eq. 3.88):
    ``[[R, (I theta + (1 - cos) w^ + (theta - sin) w^2) v], [0, 1]]``.
    """
    S = np.asarray(S, dtype=float)
    T = np.eye(4)
    w, v = S[:3], S[3:]
    if abs(theta) < _ZERO_ANGLE:
        return T
    if float(w @ w) < 1e-24:  # pure translation (prismatic)
        T[:3, 3] = v * theta
        return T
    K = VecToso3(w)
    K2 = K @ K
    s, c = math.sin(theta), math.cos(theta)
    T[:3, :3] = np.eye(3) + s * K + (1.0 - c) * K2
    T[:3, 3] = (theta * np.eye(3) + (1.0 - c) * K + (theta - s) * K2) @ v
    return T


def TransInv(T: np.ndarray) -> np.ndarray:
    """Inverse of a rigid transform ``[[R, p], [0, 1]]`` without a general matrix inverse."""
    R, p = T[:3, :3], T[:3, 3]
    Ti = np.eye(4)
    Ti[:3, :3] = R.T
    Ti[:3, 3] = -R.T @ p
    return Ti


def Adjoint(T: np.ndarray) -> np.ndarray:
    """Adjoint ``Ad_T = [[R, 0], [p^ R, R]]`` (6x6) mapping twists ``[w; v]`` between frames.

    This is the paper's ``Ad_(T)`` of eq. 4 written for Modern Robotics' ``[w; v]`` order (the
    paper's ``[[R, p^ R], [0, R]]`` is the same map for ``[v; w]``).
    """
    R, p = T[:3, :3], T[:3, 3]
    Ad = np.zeros((6, 6))
    Ad[:3, :3] = R
    Ad[3:, 3:] = R
    Ad[3:, :3] = VecToso3(p) @ R
    return Ad


def FKinSpace(M: np.ndarray, Slist: np.ndarray, thetalist: Sequence[float]) -> np.ndarray:
    """Forward kinematics, eq. 1: ``g_st(q) = exp(xi_1^ q_1) ... exp(xi_n^ q_n) g_st(0)``.

    ``M`` is the home pose ``g_st(0)`` (eq. 2), ``Slist`` the 6xn screw axes in the space (base)
    frame at q = 0 as columns ``[w; v]`` (eq. 3), ``thetalist`` the n joint values.
    """
    T = np.eye(4)
    for i, theta in enumerate(thetalist):
        T = T @ MatrixExp6(Slist[:, i], theta)
    return T @ M


def JacobianSpace(Slist: np.ndarray, thetalist: Sequence[float]) -> np.ndarray:
    """Spatial Jacobian, eq. 4: column i is ``Ad(exp(xi_1^ q_1) ... exp(xi_{i-1}^ q_{i-1})) xi_i``.

    Rows ``[w; v]`` in the base frame; ``J_s(q) qdot`` is the spatial twist of the end-effector.
    """
    Js = np.array(Slist, dtype=float, copy=True)
    T = np.eye(4)
    for i in range(1, len(thetalist)):
        T = T @ MatrixExp6(Slist[:, i - 1], thetalist[i - 1])
        Js[:, i] = Adjoint(T) @ Slist[:, i]
    return Js


def JacobianBody(Slist: np.ndarray, M: np.ndarray, thetalist: Sequence[float]) -> np.ndarray:
    """Body Jacobian ``J_b = Ad(g_st(q)^-1) J_s`` (rows ``[w; v]`` in the end-effector frame)."""
    return Adjoint(TransInv(FKinSpace(M, Slist, thetalist))) @ JacobianSpace(Slist, thetalist)
