"""Where a path parameter points: one rule for every node, script and runner.

``urdf_path: urdf/thor_rd.urdf`` or ``rules_path: config/fuzzy_rules.yaml`` are relative to the
project. They resolve, in this order:

1. an absolute path: as it is;
   ``pybullet_data://<path>`` (a model shipped with PyBullet, e.g.
   ``pybullet_data://kuka_iiwa/model.urdf``): ``<pybullet_data.getDataPath()>/<path>``, so a
   committed file names such a model without naming this machine's install;
2. ``FUZZYPI_ROOT`` set (an override: a source checkout being edited): ``$FUZZYPI_ROOT/<path>``;
3. the installed share of the package that asks (found through the ament index, as
   ``ros2 run`` users expect): ``share/<package>/<path>``;
4. else the working directory.
"""

from __future__ import annotations

import os
from pathlib import Path

ROOT_VARIABLE = 'FUZZYPI_ROOT'
PYBULLET_DATA = 'pybullet_data://'


def share_directory(package: str) -> Path | None:
    """The installed share folder of ``package``, or None where the ament index lacks it."""
    try:
        from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
    except ImportError:  # pragma: no cover - every ROS 2 install has it
        return None
    try:
        return Path(get_package_share_directory(package))
    except (PackageNotFoundError, ValueError):
        return None


def resolve_path(path: str | os.PathLike[str], package: str | None = None) -> Path:
    """Resolve a path parameter by the rule of this module's docstring."""
    text = os.fspath(path)
    if text.startswith(PYBULLET_DATA):
        return pybullet_data_path(text[len(PYBULLET_DATA) :])
    p = Path(path)
    if p.is_absolute():
        return p
    root = os.environ.get(ROOT_VARIABLE)
    if root:
        return Path(root) / p
    if package is not None:
        share = share_directory(package)
        if share is not None and (share / p).exists():
            return share / p
    return Path.cwd() / p


def pybullet_data_path(relative: str) -> Path:
    """``relative`` inside PyBullet's bundled data (the ``pybullet_data`` module of the pybullet
    wheel). Never raises: a name that is not there gives a path that does not exist, so the
    reader's error names the file."""
    try:
        import pybullet_data  # only this form needs it
    except ImportError:  # pragma: no cover - pybullet is a base requirement
        return Path(PYBULLET_DATA + relative)
    return Path(pybullet_data.getDataPath()) / relative.lstrip('/')
