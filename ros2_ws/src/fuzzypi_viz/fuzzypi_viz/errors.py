"""Errors of fuzzypi_viz, under fuzzypi_control's two kinds (so ``run_node`` exits 2 on a
configuration error, as every node does).

* :class:`VizConfigError`: a robot model, scene or bridge parameter that cannot be used (start).
* :class:`VizInputError`: a message the scene refuses at run time; it is counted by its reason
  and nothing is derived from it, the node goes on.
"""

from __future__ import annotations

from fuzzypi_control.errors import ConfigError, InputError


class VizConfigError(ConfigError):
    """A model or parameter the scene or the bridge cannot use; the message names its key."""


class VizInputError(InputError):
    """A message refused by the scene; the message is the reason (a counter's key)."""
