"""ropeplan: topology-aware manipulation planning with ropes, cables and hoses.

The reference implementation of "The Grasp Loop Signature: A Topological Representation for Manipulation Planning
with Ropes and Cables" (Mitrano & Berenson).
"""

import os
from importlib.metadata import PackageNotFoundError, version

# Offscreen rendering needs the GL platform chosen before MuJoCo is first imported; EGL works without a screen.
# Set MUJOCO_GL yourself (e.g. osmesa) to choose another.
os.environ.setdefault("MUJOCO_GL", "egl")

try:
    __version__ = version("ropeplan")
except PackageNotFoundError:  # running from a source tree without installing
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
