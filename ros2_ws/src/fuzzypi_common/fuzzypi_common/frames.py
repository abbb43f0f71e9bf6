"""Frame conventions every package reads the same way (REP-103: x forward, y left, z up)."""

from __future__ import annotations

import numpy as np


def torso_pitch(x, y, z, w):
    """Forward lean of the torso [rad] from its orientation quaternion (x, y, z, w) in world.

    The angle of the torso's z axis towards world +x, seen along world y:
    ``atan2(R[0, 2], R[2, 2])`` of the rotation matrix R. Positive = leaning forward. Scalars or
    arrays (one quaternion per element).
    """
    r02 = 2.0 * (np.multiply(x, z) + np.multiply(w, y))
    r22 = 1.0 - 2.0 * (np.multiply(x, x) + np.multiply(y, y))
    return np.arctan2(r02, r22)
