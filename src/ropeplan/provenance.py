"""What made a result: the versions of the software that a trial's course depends on (MuJoCo-free)."""

from __future__ import annotations

import sys

SOFTWARE = ("mujoco", "ompl", "mink", "numpy", "networkx")
"""The distributions whose versions a trial record keeps (``config["software"]``): physics and planning results
change between their releases (MuJoCo 4.1 changed which of a fixed seed's MPPI runs get trapped)."""


def software_versions() -> dict[str, str]:
    """The versions of Python and :data:`SOFTWARE` installed here (``"not installed"`` where absent)."""
    from importlib.metadata import PackageNotFoundError, version

    found = {"python": ".".join(map(str, sys.version_info[:3]))}
    for name in SOFTWARE:
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            found[name] = "not installed"
    return found


__all__ = ["SOFTWARE", "software_versions"]
