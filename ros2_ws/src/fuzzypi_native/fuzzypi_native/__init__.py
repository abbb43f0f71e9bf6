"""The compiled control step (C++, nanobind): what ``fuzzypi_control`` runs on every step.

* ``IKCore``: eqs. 1-7 of the paper as ``fuzzypi_control.ik.IKSolver.solve_reference`` solves
  them (PoE forward kinematics and task Jacobian, a one-sided Jacobi SVD of its own, the damped
  pseudoinverse with the null-space joint-limit term, the singularity and limit handling);
* ``ControllerCore``: one step of the PI / Fuzzy-PI law (eqs. 8-15) as
  ``fuzzypi_control.controllers.control_law`` computes it;
* ``matrix_from_pose`` and ``limit_acceleration``: the twins of
  ``fuzzypi_control.kinematics.matrix_from_pose`` and ``fuzzypi_control.control_step.
  limit_acceleration``; ``svd`` and ``sin_cos``: the SVD and the trigonometry alone, for the
  tests;
* ``ServoCore``, ``momentum_about`` and ``convex_hull``: the plant's bookkeeping of every physics
  or control step, the twins of ``fuzzypi_sim.servo.ServoReference``, ``fuzzypi_sim.momentum.
  momentum_about`` and ``fuzzypi_sim.balance.convex_hull``; ``joint_state_columns``,
  ``link_state_columns``, ``square_block`` and ``rotation_from_quaternion``: PyBullet's answers
  (tuples of floats) as the arrays ``fuzzypi_sim.world`` reads them into, the same doubles
  (``rotation_from_quaternion``: PyBullet's ``getMatrixFromQuaternion``);
* ``MujocoPlant``: the MuJoCo plant's physics steps under those servos and its read-out of a
  control step, the twin of ``fuzzypi_sim.mujoco_world.MujocoWorld``'s Python loop (its
  ``compiled=False``). It calls the libmujoco that ``import mujoco`` loaded, of the release its
  headers came from.

Use them through ``fuzzypi_control`` (``IKSolver``, ``IKStep``, ``EndEffectorController``) and
``fuzzypi_sim``, which keep the Python/numpy version of each as the tests' oracle. Built and
installed by ``make setup`` (scripts/setup.sh).
"""

from fuzzypi_native._native import (
    ControllerCore,
    IKCore,
    MujocoPlant,
    ServoCore,
    convex_hull,
    joint_state_columns,
    limit_acceleration,
    link_state_columns,
    matrix_from_pose,
    momentum_about,
    rotation_from_quaternion,
    sin_cos,
    square_block,
    svd,
)

__all__ = [
    'ControllerCore',
    'IKCore',
    'MujocoPlant',
    'ServoCore',
    'convex_hull',
    'joint_state_columns',
    'limit_acceleration',
    'link_state_columns',
    'matrix_from_pose',
    'momentum_about',
    'rotation_from_quaternion',
    'sin_cos',
    'square_block',
    'svd',
]
