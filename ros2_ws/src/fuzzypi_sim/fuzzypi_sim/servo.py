"""The joint servos of the humanoid, the same on every engine (no ROS, no engine here).

Every physics step each plant reads its movable joints' positions ``q`` and velocities ``qd``
and applies the torques of :meth:`torque` (the module docstring of :mod:`fuzzypi_sim.world`
gives the scheme): on the arm joints a PI velocity loop with a clamped integrator, on every other
joint a PD hold of the initial posture, each clamped to the joint's effort limit::

    e = target - qd                (target: the arm command on the arm joints, 0 elsewhere)
    tau = kp (q0 - q) + D_eff e,   integral = clamp(integral + e_arm dt),   tau_arm += ki integral

``D_eff`` is ``diag(damping)`` with the upper-body block implicitly discretised,
``D (M_u + dt D)^-1 M_u``, from the engine's joint-space inertia ``M_u`` of the implicit joints
(:meth:`set_mass_block`, once per control period).

:func:`joint_servos` returns the compiled :class:`fuzzypi_native.ServoCore`, which the plants run;
:class:`ServoReference` is its numpy twin, the tests' oracle (equal within 1e-12).
"""

from __future__ import annotations

import numpy as np
from fuzzypi_native import ServoCore

from fuzzypi_sim.model import JointTables

__all__ = ['ServoCore', 'ServoReference', 'joint_servos']


class ServoReference:
    """The servos in numpy, the same arguments and methods as :class:`fuzzypi_native.ServoCore`."""

    def __init__(
        self,
        kp,
        q0,
        damping,
        arm,
        ki,
        integral_limit,
        effort_limit,
        implicit,
        dt: float,
    ) -> None:
        self._kp, self._q0 = np.array(kp, dtype=float), np.array(q0, dtype=float)
        self._damping = np.array(damping, dtype=float)
        self._arm = np.array(arm, dtype=int)
        self._ki = np.array(ki, dtype=float)
        self._limit = np.array(integral_limit, dtype=float)
        self._effort = np.array(effort_limit, dtype=float)
        self._implicit = np.array(implicit, dtype=int)
        self._dt = float(dt)
        self._block = np.ix_(self._implicit, self._implicit)
        self._d_u = self._damping[self._implicit]
        self.damping_eff = np.diag(self._damping)
        self.integral = np.zeros(len(self._arm))

    def set_mass_block(self, m_u: np.ndarray) -> None:
        m_u = np.asarray(m_u, dtype=float).reshape(len(self._d_u), len(self._d_u))
        a = m_u + np.diag(self._dt * self._d_u)
        self.damping_eff[self._block] = self._d_u[:, None] * np.linalg.solve(a, m_u)

    def torque(self, q, qd, cmd, out: np.ndarray) -> None:
        target = np.zeros(len(self._kp))
        target[self._arm] = cmd
        error = target - np.asarray(qd)
        tau = self._kp * (self._q0 - np.asarray(q)) + self.damping_eff @ error
        self.integral = np.clip(
            self.integral + error[self._arm] * self._dt, -self._limit, self._limit
        )
        tau[self._arm] += self._ki * self.integral
        out[:] = np.clip(tau, -self._effort, self._effort)


def joint_servos(
    tables: JointTables, dt: float, compiled: bool = True
) -> ServoCore | ServoReference:
    """The servos of a robot's :class:`~fuzzypi_sim.model.JointTables` at physics step ``dt``."""
    kind = ServoCore if compiled else ServoReference
    return kind(
        kp=tables.kp.tolist(),
        q0=tables.q0.tolist(),
        damping=tables.damping.tolist(),
        arm=[int(i) for i in tables.arm],
        ki=tables.ki.tolist(),
        integral_limit=tables.integral_limit.tolist(),
        effort_limit=tables.effort_limits.tolist(),
        implicit=[int(i) for i in tables.implicit],
        dt=dt,
    )
