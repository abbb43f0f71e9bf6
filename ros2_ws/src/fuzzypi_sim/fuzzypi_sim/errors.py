"""Errors of fuzzypi_sim; each message names its cause (the parameter key, link or joint).

One base class, :class:`SimError`: a driver node that meets one while it starts logs the message
and exits with code 2 (``fuzzypi_sim.driver.EXIT_BAD_CONFIG``). An error raised while handling
another keeps it as its cause (``raise ... from exc``).
"""

from __future__ import annotations


class SimError(Exception):
    """Base of every error fuzzypi_sim raises."""


class SimConfigError(SimError):
    """A configuration value is missing, malformed or out of range; the message names its key."""


class ModelError(SimError):
    """The robot model (URDF) is unreadable or lacks a link or joint the simulator needs."""


class CommandError(SimError):
    """An arm command a plant cannot apply (wrong length, not finite)."""
