"""Errors of fuzzypi_bag: small classes whose messages name the cause (rosbags style)."""

from __future__ import annotations


class BagError(Exception):
    """Base class of every error this package raises on purpose."""


class DefinitionError(BagError):
    """A message definition cannot be found on this machine or parsed."""


class BagFormatError(BagError):
    """A file or folder is not a readable rosbag2 MCAP bag (foreign, damaged, unindexed)."""


class UnknownTypeError(BagError):
    """A bag holds a message type that is neither defined in the bag nor installed here."""


class ConfigError(BagError):
    """A parameter of the recorder or player has a value that cannot work."""
