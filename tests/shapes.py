"""Curves with known linking numbers, shared by the topology tests."""

from __future__ import annotations

import numpy as np


def circle(center, radius, plane="xy", n=64, phase=0.0):
    """A regular n-gon approximating a circle in a coordinate plane."""
    t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False) + phase
    c, s = radius * np.cos(t), radius * np.sin(t)
    zero = np.zeros_like(t)
    axes = {"xy": (c, s, zero), "xz": (c, zero, s), "yz": (zero, c, s)}[plane]
    return np.stack(axes, axis=1) + np.asarray(center, dtype=float)


def torus_link(k: int, n: int = 300):
    """The two components of the torus link T(2, 2k): linking number k."""
    s = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    big, small = 2.0, 0.7

    def comp(phase):
        rho = big + small * np.cos(k * s + phase)
        return np.stack([rho * np.cos(s), rho * np.sin(s), small * np.sin(k * s + phase)], axis=1)

    return comp(0.0), comp(np.pi)


def rotation(angles):
    """A rotation matrix from three Euler angles (z-y-x)."""
    a, b, c = angles
    rz = np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1]])
    ry = np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    rx = np.array([[1, 0, 0], [0, np.cos(c), -np.sin(c)], [0, np.sin(c), np.cos(c)]])
    return rz @ ry @ rx
