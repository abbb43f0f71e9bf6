"""Frame conventions every package reads the same way (REP-103: x forward, y left, z up)."""

from __future__ import annotations

import numpy as np


def torso_pitch(x, y, z, w):
    """Forward lean of the torso [rad] from its orientation quaternion (x, y, z, w) in world.

    The angle of the torso's z axis towards world +x, seen along world y:
    ``atan2(R[0, 2], R[2, 2])`` of the rotation matrix R. Positive = leaning forward. Scalars or
    arrays (one quaternion per element). Both terms scale with |q|^2, so a quaternion that is off
    unit length (PyBullet's are, by up to 5e-8) gives the same angle.
    """
    r02 = 2.0 * (np.multiply(x, z) + np.multiply(w, y))
    r22 = np.multiply(w, w) + np.multiply(z, z) - np.multiply(x, x) - np.multiply(y, y)
    return np.arctan2(r02, r22)
