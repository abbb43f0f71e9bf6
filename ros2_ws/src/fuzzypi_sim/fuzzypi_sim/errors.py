"""Errors of the simulator core; each message names its cause."""

from __future__ import annotations


class SimError(Exception):
    """Base of every error the simulator core raises."""


class SimConfigError(SimError):
    """A configuration value is missing, malformed or out of range."""


class ModelError(SimError):
    """The robot model (URDF) lacks a link or joint the simulator needs."""


class CommandError(SimError):
    """An arm command the core cannot apply (wrong length, not finite)."""
