from __future__ import annotations

import numpy as np
import pytest

from ropeplan.cli import main
from ropeplan.sim.render import RenderingUnavailable, VideoRecorder, WorldRenderer


@pytest.fixture(scope="module")
def renderer(untangle_trial):
    try:
        r = WorldRenderer(untangle_trial.world, width=320, height=240)
    except RenderingUnavailable as exc:  # pragma: no cover - depends on the machine's GL
        pytest.skip(str(exc))
    yield r
    r.close()


def test_picture_shows_the_scene_and_the_overlays(renderer, untangle_trial):
    untangle_trial.world.restore(untangle_trial.initial)
    plain = renderer.render(overlays=False)
    drawn = renderer.render()
    assert plain.shape == (240, 320, 3) and plain.dtype == np.uint8
    assert plain.std() > 10  # not a blank frame
    changed = np.any(plain != drawn, axis=-1).mean()
    assert changed > 0.002  # skeleton, grasp loop and goal drawn in

    # the linked grasp loop is drawn red: there are strongly red pixels only with overlays
    def reddish(img):
        r, g, b = (img[..., k].astype(int) for k in range(3))
        return ((r > 120) & (r > 2 * g) & (r > 2 * b)).sum()

    assert reddish(drawn) > reddish(plain) + 20


def test_video_recorder_writes_mp4(renderer, tmp_path):
    path = tmp_path / "clip.mp4"
    with VideoRecorder(path, fps=10) as video:
        for _ in range(5):
            video.add(renderer.render())
    assert video.frames == 5
    assert path.stat().st_size > 1000


def test_show_command_writes_a_png(tmp_path, capsys):
    out = tmp_path / "scene.png"
    assert main(["show", "threading", "--seed", "1", "--out", str(out), "--width", "320", "--height", "240"]) == 0
    assert out.stat().st_size > 5000
    text = capsys.readouterr().out
    assert "GLSignature({(0, 0, 0)})" in text
