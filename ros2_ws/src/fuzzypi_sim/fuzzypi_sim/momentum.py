"""Upper-body angular momentum: what ``/torso/angular_momentum`` carries (no ROS, no engine here).

The upper body is the subtree of the model rooted at the ``torso`` link: torso, head, both arms
with their tool flanges, and the payload. Its angular momentum about the torso link frame's origin
``o`` (a point moving with the torso), in world-aligned axes, with absolute (world) velocities::

    L = sum_i [ R_i I_i R_i^T omega_i + m_i (c_i - o) x v_i ]     [N m s]

with, for link ``i``: mass ``m_i``, principal inertia ``I_i`` about its centre of mass in its
inertial frame of world orientation ``R_i``, world position ``c_i`` and world velocity ``v_i`` of
its centre of mass and world angular velocity ``omega_i``. This is the paper's "angular momentum at
the torso" whose Y (pitch) component feeds the Fuzzy-PI law (eq. 15, e_h,y).

:func:`momentum_about` is the sum; each plant reads its per-link inputs from its engine
(:func:`fuzzypi_sim.bullet.link_bodies`, :mod:`fuzzypi_sim.mujoco_world`). The kinematic mock
plant computes the same quantity with Pinocchio
(:meth:`fuzzypi_sim.kinematic.KinematicArm.upper_body_momentum`).

:func:`body_joint_inertia` is the other rigid-body sum a plant needs: the joint-space inertia
one body adds to the joints that carry it (the PyBullet plant's payload once picked up).
"""

from __future__ import annotations

import numpy as np


def momentum_about(
    point: np.ndarray,
    mass: np.ndarray,
    inertia: np.ndarray,
    com: np.ndarray,
    rot: np.ndarray,
    v: np.ndarray,
    w: np.ndarray,
) -> np.ndarray:
    """Angular momentum of rigid bodies about ``point`` in world axes (see module docstring).

    Shapes: mass (n,), inertia (n, 3) principal moments, com/v/w (n, 3) world, rot (n, 3, 3)
    world orientation of each inertial frame.
    """
    spin = np.einsum('nij,nj,nkj,nk->ni', rot, inertia, rot, w)
    orbit = cross(com - point, mass[:, None] * v)
    return (spin + orbit).sum(axis=0)


def body_joint_inertia(
    mass: float,
    inertia: np.ndarray,
    com: np.ndarray,
    axes: np.ndarray,
    points: np.ndarray,
) -> np.ndarray:
    """The joint-space inertia (k, k) [kg m^2] one rigid body adds to the k revolute joints that
    carry it, from its kinetic energy: with ``axes`` (k, 3) the joints' world unit axes,
    ``points`` (k, 3) a point on each, ``com`` its centre of mass and ``inertia`` (3, 3) about it
    in world axes, ``M_ab = m (u_a x (c - p_a)) . (u_b x (c - p_b)) + u_a^T I u_b``."""
    linear = cross(axes, np.asarray(com) - points)
    return mass * linear @ linear.T + axes @ inertia @ axes.T


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` of 3-vectors (last axis), bit for bit, without its per-call overhead."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    np.subtract(a1 * b2, a2 * b1, out=out[..., 0])
    np.subtract(a2 * b0, a0 * b2, out=out[..., 1])
    np.subtract(a0 * b1, a1 * b0, out=out[..., 2])
    return out
