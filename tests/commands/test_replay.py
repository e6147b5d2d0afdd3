"""``ropeplan replay`` in a real browser: Debian's Chromium, headless, driven by Playwright, over the replay of a
short trial. The page loads with no console error and no request but its own file, its WebGL canvas is not blank,
the play button moves the timeline, and a click on a grasp change's marker shows the record's signature of that
change in the caption."""

from __future__ import annotations

import io
import json
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from ropeplan.cli import main

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless=new",
    "--no-sandbox",
    "--use-angle=swiftshader",  # WebGL without a GPU
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
README_SCREENSHOT = ROOT / "docs" / "images" / "replay_untangle_7.png"

try:
    from playwright.sync_api import sync_playwright
except ImportError:  # pragma: no cover - depends on the machine
    sync_playwright = None

needs_browser = pytest.mark.skipif(
    sync_playwright is None or not CHROMIUM.exists(),
    reason="needs Playwright (pip install playwright) and Debian's chromium at /usr/bin/chromium (apt install "
    "chromium); Playwright's own browsers are not used",
)


def run_and_replay(tmp: Path, argv: list[str]) -> tuple[dict[str, Any], Path]:
    """Run ``ropeplan run ARGV`` with a record and a trajectory in ``tmp``, then ``ropeplan replay``; the record
    and the page."""
    record, page = tmp / "trial.json", tmp / "trial.html"
    code = main(["run", *argv, "--out", str(record), "--trajectory", str(tmp / "trial.npz")])
    assert code in (0, 1), "the trial ran (success or failure) and its record was written"
    assert main(["replay", str(record), "--out", str(page)]) == 0
    return json.loads(record.read_text()), page


def check_in_browser(page_path: Path, record: dict[str, Any], screenshot: Path | None = None) -> dict[str, Any]:
    """Open the page in headless Chromium and check it (see the module's docstring); what it saw."""
    assert sync_playwright is not None
    with sync_playwright() as playwright, tempfile.TemporaryDirectory() as profile:
        browser = playwright.chromium.launch_persistent_context(
            profile,
            executable_path=str(CHROMIUM),
            args=CHROMIUM_ARGS,
            headless=True,
            viewport={"width": 1200, "height": 750},
        )
        try:
            page = browser.new_page()
            console: list[str] = []
            requests: list[str] = []
            page.on(
                "console", lambda m: console.append(f"{m.type}: {m.text}") if m.type in ("error", "warning") else None
            )
            page.on("pageerror", lambda e: console.append(f"page error: {e}"))

            def refuse(route: Any) -> None:  # every request is seen here; only the page's own file is served
                requests.append(route.request.url)
                if route.request.url == page_path.as_uri():
                    route.continue_()
                else:
                    route.abort()

            page.route("**/*", refuse)
            page.goto(page_path.as_uri())
            page.wait_for_selector("body[data-ready=true]", timeout=60_000)
            start_caption = page.inner_text("#caption-line")
            # playing moves the timeline on (to the end at most, where it stops); a second click pauses
            target = min(2, page.evaluate("window.replay.frames") - 1)
            page.click("#play")
            for _ in range(100):  # polled from here: the page's security policy refuses evaluated strings
                played = int(page.input_value("#timeline"))
                if played >= target:
                    break
                page.wait_for_timeout(100)
            if "pause" in page.inner_text("#play"):
                page.click("#play")
            canvas = np.asarray(_png(page.locator("canvas").screenshot()))
            changes = [m for m in page.evaluate("window.replay.markers") if m["kind"] == "grasp-change"]
            shown = []
            for marker in changes:
                page.locator(f"#markers .grasp-change[data-frame='{marker['frame']}']").first.click()
                shown.append((marker, page.input_value("#timeline"), page.inner_text("#caption-line")))
            if screenshot is not None:  # at the first PlanGrasp call: the loops before the change, the candidates
                page.locator("#markers .plan-grasp").first.click()
                page.screenshot(path=str(screenshot))
        finally:
            browser.close()
    assert console == []
    assert requests == [page_path.as_uri()]
    # not blank: the scene's many shades, not one clear colour
    assert canvas.shape[0] > 100 and canvas.std() > 10 and len(np.unique(canvas.reshape(-1, 3), axis=0)) > 100
    assert played >= target > 0
    assert start_caption.startswith("iteration 0 | start | G_L ")
    assert start_caption.endswith(f"G_L {json.dumps(record['signatures'][0])}")
    assert len(changes) == len(record["grasps"]) - 1, "a marker per executed grasp change"
    for marker, slider, caption in shown:
        assert slider == str(marker["frame"])
        assert caption.endswith(f"G_L {json.dumps(record['signatures'][marker['change']])}")
    return {"changes": shown, "start": start_caption}


def _png(data: bytes) -> Any:
    from PIL import Image

    return Image.open(io.BytesIO(data)).convert("RGB")


@needs_browser
@pytest.mark.slow
def test_the_replay_of_a_short_trial_in_chromium(tmp_path):
    # Pulling trial 0 starts with nothing grasped, so PlanGrasp runs and its grasp change is executed at the first
    # iteration: the shortest trial with a grasp change (two iterations, about 20 s)
    record, page = run_and_replay(tmp_path, ["pulling", "--seed", "0", "--iterations", "2"])
    assert len(record["grasps"]) == 2 and record["regrasps"][0]["iteration"] == 0
    assert page.stat().st_size < 3_000_000
    seen = check_in_browser(page, record)
    (_, _, caption), *_ = seen["changes"]
    assert caption.startswith("iteration 0 | MPPI | G_L [[")  # the grasp loop the change made


@needs_browser
@pytest.mark.slow
def test_the_replay_of_untangle_seed_7_in_chromium(tmp_path):
    # the README's picture: Untangle trial 7 with the signature method undoes its entanglement in two grasp changes
    # (docs/results-mujoco42); ROPEPLAN_UPDATE_SCREENSHOTS=1 writes the page's screenshot into docs/images
    record, page = run_and_replay(tmp_path, ["untangle", "--seed", "7"])
    shot = tmp_path / "replay.png"
    check_in_browser(page, record, screenshot=shot)
    assert record["signatures"][0] != record["signatures"][-1]
    if os.environ.get("ROPEPLAN_UPDATE_SCREENSHOTS") == "1":
        shutil.copyfile(shot, README_SCREENSHOT)


@needs_browser
@pytest.mark.slow
@pytest.mark.parametrize(
    "argv",
    [
        ["threading", "--seed", "0", "--iterations", "3"],
        ["--scene-file", str(ROOT / "examples" / "scenes" / "hose_gate.toml"), "--seed", "0", "--iterations", "2"],
        ["pulling", "--method", f"{ROOT / 'examples' / 'random_regrasp.py'}:RandomRegrasp", "--iterations", "2"],
        ["untangle", "--robot", "openarm", "--scene", "acceptance=any", "--seed", "0", "--iterations", "2"],
    ],
    ids=["threading", "scene-file", "plug-in", "openarm-meshes"],
)
def test_every_kind_of_record_replays(tmp_path, argv):
    # a few iterations of each: what differs between them is what the page draws (fixtures, a scene's own
    # obstacles, a plug-in's candidates, a robot of meshes), not how the trial ends
    record, page = run_and_replay(tmp_path, argv)
    check_in_browser(page, record)


def test_a_record_without_a_trajectory_names_the_option(tmp_path, capsys):
    record = tmp_path / "trial.json"
    record.write_text(json.dumps({"task": "pulling", "method": "signature", "seed": 0, "trajectory": ""}))
    assert main(["replay", str(record), "--out", str(tmp_path / "trial.html")]) == 2
    err = capsys.readouterr().err
    assert "names no trajectory" in err and "--trajectory" in err
    assert not (tmp_path / "trial.html").exists()


def test_the_output_path_is_checked_before_the_record_is_read(tmp_path, capsys):
    assert main(["replay", str(tmp_path / "missing.json"), "--out", str(tmp_path / "no" / "trial.html")]) == 2
    assert "--out" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "missing.json"), "--out", str(tmp_path / "trial.html")]) == 2
    assert "RECORD: no such file" in capsys.readouterr().err


def test_the_trajectory_of_another_trial_is_refused(tmp_path, capsys):
    from ropeplan.sim import make_trial
    from ropeplan.tasks.recording import caption
    from ropeplan.tasks.trajectory import TrajectoryRecorder

    world = make_trial("threading", 0).world  # made in a tenth of a second
    states = TrajectoryRecorder(world, task="threading", seed=0)
    states.frame(world, caption(0, "start", world))
    states.save(tmp_path / "trial.npz")
    record = tmp_path / "trial.json"
    record.write_text(json.dumps({"task": "threading", "method": "signature", "seed": 3, "trajectory": "trial.npz"}))
    assert main(["replay", str(record), "--out", str(tmp_path / "trial.html")]) == 2
    assert "the record's trajectory: " in capsys.readouterr().err and not (tmp_path / "trial.html").exists()
    record.write_text(json.dumps({"task": "threading", "method": "signature", "seed": 0, "trajectory": "trial.npz"}))
    assert main(["replay", str(record), "--out", str(tmp_path / "trial.html")]) == 0


def test_a_file_that_is_not_a_trajectory_is_named(tmp_path, capsys):
    record, other = tmp_path / "trial.json", tmp_path / "other.npz"
    record.write_text(json.dumps({"task": "pulling", "method": "signature", "seed": 0}))
    np.savez(other, x=np.zeros(3))
    assert main(["replay", str(record), "--trajectory", str(other), "--out", str(tmp_path / "t.html")]) == 2
    assert "--trajectory" in capsys.readouterr().err
