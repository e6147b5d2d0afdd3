"""Offscreen pictures and videos of a world, with the topology drawn in.

The picture shows the scene as MuJoCo renders it plus overlays: the skeleton's obstacle loops (dark blue), each
grasp loop coloured by its h-signature (a loop linked with nothing is grey; each distinct linked element gets its
own colour), the goal region (a translucent green sphere) and the keypoint (a red dot).

Rendering needs an OpenGL platform without a screen: EGL (the default set by :mod:`ropeplan.sim`) or OSMesa. Set
``MUJOCO_GL`` before ropeplan or mujoco is first imported to choose; a missing platform raises
:class:`RenderingUnavailable` with what to install.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from ropeplan.sim.world import World

# colours of linked grasp-loop elements, in order of first appearance
PALETTE = np.array(
    [[0.90, 0.10, 0.10], [0.10, 0.45, 0.95], [0.95, 0.60, 0.05], [0.60, 0.10, 0.80], [0.0, 0.65, 0.55]],
    dtype=np.float32,
)
UNLINKED = np.array([0.25, 0.25, 0.25], dtype=np.float32)
SKELETON_RGBA = np.array([0.05, 0.1, 0.45, 1.0], dtype=np.float32)


class RenderingUnavailable(RuntimeError):
    """No offscreen OpenGL platform could be used."""


@dataclass(frozen=True)
class CameraView:
    """A free camera: what it looks at and from where (degrees)."""

    lookat: tuple[float, float, float] = (0.0, 0.5, 0.2)
    distance: float = 2.6
    azimuth: float = 60.0
    elevation: float = -28.0


VIEWS = {
    "untangle": CameraView(lookat=(-0.15, 0.6, 0.2), distance=2.3, azimuth=160.0, elevation=-22.0),
    "threading": CameraView(lookat=(0.1, 0.4, 0.4), distance=2.4, azimuth=115.0, elevation=-22.0),
    "pulling": CameraView(lookat=(0.4, 0.5, -0.3), distance=3.3, azimuth=60.0, elevation=-45.0),
}


class WorldRenderer:
    """Renders a world's current state to RGB arrays. Use as a context manager or call :meth:`close`."""

    def __init__(self, world: World, *, width: int = 640, height: int = 480, view: CameraView | None = None) -> None:
        self.world = world
        model = world.model
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        try:
            self._renderer = mujoco.Renderer(model, height=height, width=width)
        except Exception as exc:  # mujoco raises several types for a missing GL platform
            raise RenderingUnavailable(
                f"offscreen rendering failed ({exc}). ropeplan sets MUJOCO_GL=egl by default; on a machine without "
                "EGL install OSMesa (Debian: apt install libosmesa6) and run with MUJOCO_GL=osmesa."
            ) from exc
        self.camera = mujoco.MjvCamera()
        mujoco.mjv_defaultFreeCamera(model, self.camera)
        v = view or VIEWS.get(world.scene.name, CameraView())
        self.camera.type = mujoco.mjtCamera.mjCAMERA_FREE
        self.camera.lookat[:] = v.lookat
        self.camera.distance = v.distance
        self.camera.azimuth = v.azimuth
        self.camera.elevation = v.elevation

    def __enter__(self) -> WorldRenderer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        self._renderer.close()

    def render(self, *, overlays: bool = True) -> NDArray[np.uint8]:
        """(height, width, 3) uint8 picture of the current state."""
        r = self._renderer
        r.update_scene(self.world.data, camera=self.camera)
        if overlays:
            self._draw_overlays(r.scene)
        return r.render()

    def _draw_overlays(self, scene: mujoco.MjvScene) -> None:
        world = self.world
        for loop in world.skeleton.values():
            _polyline(scene, np.vstack([loop, loop[:1]]), SKELETON_RGBA, 0.008)
        if world.instability is None:
            sig = world.signature()
            colours: dict[tuple[int, ...], NDArray[np.float32]] = {}
            for loop, h in zip(sig.loops, sig.loop_h, strict=True):
                if any(h):
                    colour = colours.setdefault(h, PALETTE[len(colours) % len(PALETTE)])
                else:
                    colour = UNLINKED
                _polyline(scene, np.vstack([loop, loop[:1]]), np.array([*colour, 0.9], dtype=np.float32), 0.007)
            _sphere(scene, world.keypoint(), 0.02, np.array([0.9, 0.05, 0.05, 1.0], dtype=np.float32))
        _sphere(
            scene,
            np.asarray(world.scene.goal_point),
            world.scene.goal_radius,
            np.array([0.1, 0.8, 0.2, 0.35], dtype=np.float32),
        )


def _add_geom(scene: mujoco.MjvScene) -> mujoco.MjvGeom | None:
    if scene.ngeom >= scene.maxgeom:
        return None
    g = scene.geoms[scene.ngeom]
    scene.ngeom += 1
    return g


def _polyline(scene: mujoco.MjvScene, points: NDArray[np.float64], rgba: NDArray[np.float32], width: float) -> None:
    for a, b in itertools.pairwise(points):
        if np.linalg.norm(b - a) < 1e-9:
            continue
        g = _add_geom(scene)
        if g is None:
            return
        mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3), np.zeros(9), rgba)
        mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, width, a, b)


def _sphere(scene: mujoco.MjvScene, center: NDArray[np.float64], radius: float, rgba: NDArray[np.float32]) -> None:
    g = _add_geom(scene)
    if g is not None:
        mujoco.mjv_initGeom(
            g,
            mujoco.mjtGeom.mjGEOM_SPHERE,
            np.array([radius, 0, 0]),
            np.asarray(center, float),
            np.eye(3).ravel(),
            rgba,
        )


def captioned(image: NDArray[np.uint8], text: str) -> NDArray[np.uint8]:
    """The picture with ``text`` on a dark band along its top (Pillow's default font)."""
    from PIL import Image, ImageDraw

    picture = Image.fromarray(image)
    draw = ImageDraw.Draw(picture)
    band = max(14, image.shape[0] // 24)
    draw.rectangle((0, 0, image.shape[1], band + 4), fill=(20, 20, 20))
    draw.text((6, 2), text, fill=(255, 255, 255))
    return np.asarray(picture, dtype=np.uint8)


class EpisodeVideo:
    """A video of a trial as it runs: the episode loops call :meth:`frame` after every control step and for every
    recorded state of an executed grasp change (:mod:`ropeplan.tasks.recording`), each with its caption (iteration,
    phase, the live G_L-signature). Use as a context manager or call :meth:`close`.

    Raises:
        RenderingUnavailable: when offscreen rendering is not available on this machine.
    """

    def __init__(self, world: World, path: str | Path, *, fps: float = 5.0, width: int = 640, height: int = 480):
        self.path = Path(path)
        self._renderer = WorldRenderer(world, width=width, height=height)
        self._video = VideoRecorder(self.path, fps=fps)

    @property
    def frames(self) -> int:
        return self._video.frames

    def frame(self, world: World, caption: object) -> None:
        """Add a frame of ``world``'s current state with ``caption`` (its ``str``) drawn on it."""
        from ropeplan.timing import phase

        with phase("rendering"):
            self._renderer.world = world
            self._video.add(captioned(self._renderer.render(), str(caption)))

    def close(self) -> None:
        try:
            self._video.close()
        finally:
            self._renderer.close()

    def __enter__(self) -> EpisodeVideo:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def save_png(image: NDArray[np.uint8], path: str | Path) -> None:
    """Write ``image`` as a PNG to ``path``, whole or not at all (a link there, the user's own name, is followed)."""
    from PIL import Image

    from ropeplan.files import atomic_path

    with atomic_path(path, follow=True) as tmp:
        Image.fromarray(image).save(tmp, format="PNG")


class VideoRecorder:
    """Writes frames to an MP4 file through imageio-ffmpeg (its bundled ffmpeg; nothing is downloaded).

    Example:
        >>> with WorldRenderer(world) as r, VideoRecorder("out.mp4", fps=25) as video:  # doctest: +SKIP
        ...     for _ in range(50):
        ...         world.control_step(command)
        ...         video.add(r.render())
    """

    def __init__(self, path: str | Path, *, fps: float = 25.0) -> None:
        import imageio.v2 as imageio

        from ropeplan.files import atomic_path

        self.path = Path(path)
        self.frames = 0
        # FFmpeg writes a temporary file beside the video, renamed onto it by a good close: a failed video never
        # leaves a part of itself, nor replaces an older one
        self._place = atomic_path(self.path, follow=True)
        self._tmp = self._place.__enter__()
        try:
            self._writer = imageio.get_writer(str(self._tmp), fps=fps, codec="libx264", quality=7, macro_block_size=8)
        except BaseException as exc:
            self._place.__exit__(type(exc), exc, exc.__traceback__)
            raise

    def add(self, frame: NDArray[np.uint8]) -> None:
        self._writer.append_data(frame)
        self.frames += 1

    def close(self) -> None:
        """Finish the video and put it in place.

        Raises:
            OSError: when FFmpeg failed or the file could not be put in place (nothing is left at the path then).
        """
        try:
            self._writer.close()
        except BaseException as exc:
            self._place.__exit__(type(exc), exc, exc.__traceback__)
            raise OSError(f"could not write the video {self.path} ({exc})") from exc
        self._place.__exit__(None, None, None)

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
