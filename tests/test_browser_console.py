"""The console in a real Chromium (Playwright): category and image goals from the page, the
decision log streaming, history, the review page, and a viser canvas that really drew.

Screenshots land in test-artifacts/. With CI=true a missing Chromium fails instead of skipping.
"""

from __future__ import annotations

import io
import os
import re
from pathlib import Path

import numpy as np
import pytest
from conftest import free_port, png_bytes, running_server, scripted_settings
from PIL import Image

from missions.runner import navigator_available

CHROMIUM = "/usr/bin/chromium"
ARTIFACTS = Path(__file__).resolve().parents[1] / "test-artifacts"
ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--disable-gpu-sandbox", "--disable-background-networking",
        "--disable-component-update", "--disable-sync", "--no-first-run"]

pytestmark = [pytest.mark.browser, pytest.mark.slow]


def _browser_or_skip():
    missing = None
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing = "playwright is not installed"
    if missing is None and not Path(CHROMIUM).exists():
        missing = f"{CHROMIUM} is missing (make test installs Debian's chromium)"
    if missing:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail(f"browser tests must run in CI: {missing}")
        pytest.skip(missing)
    return sync_playwright


@pytest.fixture(scope="module")
def console(tmp_path_factory):
    sync_playwright = _browser_or_skip()
    data = tmp_path_factory.mktemp("browser") / "data"
    settings = scripted_settings(data, live=True, viser_port=free_port(), scripted_step_s=0.04)
    if navigator_available():  # real missions on small scenes with the perfect simulated VLM
        # as fast as it can: the page still gets every event over SSE, the suite stays within its time
        settings.source, settings.vlm_preset, settings.max_steps, settings.realtime = "sim", "perfect", 150, False
    ARTIFACTS.mkdir(exist_ok=True)
    with running_server(settings) as base, sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        context = browser.new_context(viewport={"width": 1440, "height": 900})  # a fresh profile
        page = context.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda e: errors.append(str(e)))
        yield base, page, errors
        context.close()
        browser.close()


def scene_pixels(png: bytes) -> np.ndarray:
    """The lower middle of a viser screenshot: the 3-D view only, clear of viser's control
    panel (top right), its notices (top left) and the axes gizmo (bottom left)."""
    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(np.int16)
    h, w = img.shape[:2]
    return img[int(0.5 * h): int(0.95 * h), int(0.15 * w): int(0.85 * w)]


def nonblank(png: bytes) -> tuple[int, float]:
    """(distinct colours, pixel std) of the 3-D view: a blank canvas has ~1 colour and std ~0."""
    px = scene_pixels(png)
    return len(np.unique(px.reshape(-1, 3)[::7], axis=0)), float(px.std())


def wait_finished(page, timeout_ms: int = 90_000) -> str:
    try:
        page.wait_for_selector("#m-status .badge:is([data-status=succeeded],[data-status=failed],[data-status=canceled])",
                               timeout=timeout_ms)
    except Exception:
        page.screenshot(path=str(ARTIFACTS / "failed-wait.png"), full_page=True)
        raise
    return page.get_attribute("#m-status .badge", "data-status")


def test_category_goal_from_the_page_streams_the_decision_log(console):
    base, page, errors = console
    page.goto(base + "/")
    page.wait_for_function("document.querySelectorAll('#vocabulary option').length >= 6")
    page.fill("#category", "chair")
    page.select_option("#scene", "seed-1")
    page.click("#start")
    page.wait_for_selector("#m-status .badge")
    page.wait_for_selector("#log li[data-type=verification]", timeout=90_000)
    page.wait_for_selector("#camera img", timeout=30_000)
    status = wait_finished(page)
    assert status in ("succeeded", "failed")
    log = page.locator("#log li")
    assert log.count() >= 3
    assert page.locator("#log li[data-type='mission.status']").count() >= 1
    text = page.inner_text("#log")
    assert re.search(r"Stage [12]", text)
    assert int(page.inner_text("#metrics div:first-child b")) > 0, "live steps counted"
    page.screenshot(path=str(ARTIFACTS / "console-category.png"), full_page=True)
    assert not errors, errors


def test_image_goal_from_the_page_with_keyboard_tabs(console, tmp_path):
    base, page, errors = console
    page.goto(base + "/")
    page.wait_for_function("document.querySelectorAll('#vocabulary option').length >= 6")
    page.focus("#tab-category")
    page.keyboard.press("ArrowRight")
    page.keyboard.press("ArrowRight")  # category -> text -> image, by keyboard
    assert page.get_attribute("#tab-image", "aria-selected") == "true"
    assert page.is_visible("#image-file") and not page.is_visible("#category")
    # a bad file is refused with a reason shown on the page
    bad = tmp_path / "notes.png"
    bad.write_bytes(b"not an image at all")
    page.set_input_files("#image-file", str(bad))
    page.wait_for_selector("#form-error:has-text('not a decodable image')")
    good = tmp_path / "goal.png"
    good.write_bytes(png_bytes(96, 72))
    with page.expect_response(lambda r: r.url.endswith("/api/v1/goal-images") and r.status == 201):
        page.set_input_files("#image-file", str(good))
    assert page.is_visible("#image-preview")
    if navigator_available():
        # a real photo of nothing in the house would only fail; let the simulator take one in house 1
        page.select_option("#scene", "seed-1")
        with page.expect_response(lambda r: r.url.endswith("/goal-images/sample") and r.status == 201):
            page.click("#shoot")
        page.wait_for_selector("#image-info:has-text('in house 1')")
    else:
        page.fill("#max-steps", "40")
    page.click("#start")
    page.wait_for_selector("#log li", timeout=60_000)
    status = wait_finished(page)
    assert status in ("succeeded", "failed")
    assert "image goal" in page.inner_text("#m-info")
    page.screenshot(path=str(ARTIFACTS / "console-image.png"), full_page=True)
    # the viser scene embedded on the console drew something
    page.wait_for_timeout(1500)
    colours, std = nonblank(page.locator("#viser").screenshot())
    assert colours > 20 and std > 5, (colours, std)
    assert not errors, errors


def test_history_and_review_replay(console):
    base, page, errors = console
    page.goto(base + "/missions")
    page.wait_for_selector("#missions tbody tr")
    rows = page.locator("#missions tbody tr")
    assert rows.count() >= 2
    page.screenshot(path=str(ARTIFACTS / "history.png"), full_page=True)
    page.select_option("#f-kind", "image")
    page.click("#filters button[type=submit]")
    page.wait_for_function("document.querySelectorAll('#missions tbody tr').length === 1")
    # open the review page of the finished image mission
    page.click("#missions tbody tr a")
    page.wait_for_url(re.compile(r"/missions/m-"))
    page.wait_for_selector("#log li", timeout=30_000)
    page.wait_for_selector("#r-result div")
    assert page.is_visible("#r-goal-image")
    slider_max = int(page.get_attribute("#slider", "max"))
    assert slider_max > 10
    # step back by keyboard, then jump by clicking a log entry: the replay scene follows
    with page.expect_response(lambda r: r.url.endswith("/replay") and r.status == 200):
        page.click("#prev")
    assert int(page.input_value("#slider")) == slider_max - 1
    entry = page.locator("#log li").nth(1)
    seq = int(entry.get_attribute("data-seq"))
    with page.expect_response(lambda r: r.url.endswith("/replay") and r.status == 200):
        entry.click()
    assert int(page.input_value("#slider")) == seq
    frame = page.frame_locator("#viser")
    frame.locator("canvas").first.wait_for(timeout=30_000)
    page.wait_for_timeout(2500)  # let WebGL draw the replayed state
    early = page.locator("#viser").screenshot(path=str(ARTIFACTS / "review-viser-start.png"))
    # then to the end, where map, robot, trajectory and scene graph are all drawn
    last = page.locator("#log li").last
    with page.expect_response(lambda r: r.url.endswith("/replay") and r.status == 200):
        last.click()
    page.wait_for_timeout(2500)
    png = page.locator("#viser").screenshot(path=str(ARTIFACTS / "review-viser.png"))
    colours, std = nonblank(png)
    assert colours > 20 and std > 5, f"viser canvas looks blank: {colours} colours, std {std:.1f}"
    changed = np.abs(scene_pixels(png) - scene_pixels(early)).max(axis=2) > 30
    assert changed.mean() > 0.01, f"the replayed events changed only {changed.mean():.2%} of the 3-D view"
    page.screenshot(path=str(ARTIFACTS / "review.png"), full_page=True)
    assert not errors, errors
