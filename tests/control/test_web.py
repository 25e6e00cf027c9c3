"""The live viewer end to end: a headless Chromium opens the page, types commands, and the
parsed task shown and the character's policy change."""

import shutil
import time

import pytest
import torch

chromium = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(chromium is None, reason="Debian chromium is not installed (make setup installs it)")


def _wait(predicate, timeout=20.0):
    end = time.time() + timeout
    while time.time() < end:
        if predicate():
            return True
        time.sleep(0.1)
    return False


def _settled(read, quiet=1.5, timeout=20.0):
    """Whether `read()` stops changing for `quiet` seconds within `timeout`."""
    end, last, since = time.time() + timeout, read(), time.time()
    while time.time() < end:
        time.sleep(0.1)
        now = read()
        if now != last:
            last, since = now, time.time()
        elif time.time() - since >= quiet:
            return True
    return False


def test_page_loads_and_typed_commands_drive_the_character(policies_dir):
    from playwright.sync_api import sync_playwright

    from padl.control.web import WebViewer

    viewer = WebViewer("127.0.0.1", 0, policies_dir).start()
    try:
        assert _wait(lambda: viewer.steps > 5)  # simulating before any command
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, headless=True,
                                        args=["--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"])
            page = browser.new_page()
            page.goto(f"http://127.0.0.1:{viewer.port}")
            # viser renders each text box as a labelled row: the input follows its label
            task_box = page.locator("xpath=//*[normalize-space(text())='Task command']/following::input[1]")
            task_box.wait_for(timeout=30000)
            task_box.fill("knock over the navy block")
            task_box.press("Enter")
            page.get_by_text("strike", exact=False).first.wait_for(timeout=20000)
            assert _wait(lambda: viewer.controller.task_command == "knock over the navy block")
            assert viewer.controller.current()[:2] == ("strike", "blue")
            skill_box = page.locator("xpath=//*[normalize-space(text())='Skill command']/following::input[1]")
            skill_box.fill("sprint forward")
            skill_box.press("Enter")
            assert _wait(lambda: viewer.controller.skill_command == "sprint forward")
            steps = viewer.steps
            task_box.fill("look at the maroon block")
            task_box.press("Enter")
            page.get_by_text("facing", exact=False).first.wait_for(timeout=20000)
            assert viewer.controller.current()[:3] == ("facing", "red", "sprint forward")
            assert _wait(lambda: viewer.steps > steps + 3)  # the facing policy is driving
            # an over-long command is refused and nothing changes
            task_box.fill("go to the green block " + "x" * 600)
            task_box.press("Enter")
            assert _wait(lambda: "limited" in viewer.status)
            assert viewer.controller.task_command == "look at the maroon block"
            # cleared, the task box leaves the skill command to the skill policy alone
            task_box.fill("")
            task_box.press("Enter")
            assert _wait(lambda: viewer.controller.task_command == "")
            assert viewer.controller.current()[:3] == ("skill", None, "sprint forward")
            steps = viewer.steps
            assert _wait(lambda: viewer.steps > steps + 3) and "the skill policy" in viewer.status
            browser.close()
    finally:
        viewer.close()


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 2**20


def test_the_viewer_under_abuse(policies_dir):
    """Several pages at once, hundreds of commands a second (oversized, malformed, unicode, from
    many threads as viser's callbacks arrive), pages closed abruptly: the simulation keeps
    running near real time, every page shows the same last command, and memory stays flat."""
    import threading

    from playwright.sync_api import sync_playwright

    from padl.control.web import MAX_COMMAND_CHARS, WebViewer

    viewer = WebViewer("127.0.0.1", 0, policies_dir).start()
    hostile = ["", "   ", "\x00\x07\x1b[31m", "x" * (MAX_COMMAND_CHARS + 1), "🗡️ knock over the 🟥 block",
               "go to the red block, then " * 40, "face\nthe\nblue\nblock", "\ud800", "walk to the purple block"]
    good = ["knock over the blue block", "go to the red block", "face the green block"]
    try:
        assert _wait(lambda: viewer.steps > 5)
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, headless=True,
                                        args=["--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"])
            pages = [browser.new_page() for _ in range(3)]
            for page in pages:
                page.goto(f"http://127.0.0.1:{viewer.port}")
            for page in pages:
                page.locator("xpath=//*[normalize-space(text())='Task command']/following::input[1]").wait_for(
                    timeout=90000)
            for text in good + hostile:  # warm the parser's caches once
                viewer.set_commands(task=text)

            def burst(n: int, seed: int) -> None:
                for i in range(n):
                    commands = hostile + good
                    text = commands[(i * 7 + seed) % len(commands)]
                    viewer.set_commands(task=text, skill=text if i % 3 == 0 else None)

            def hammer(rounds: int) -> float:
                """rounds x 4 threads x 100 commands; -> commands per second."""
                start = time.perf_counter()
                for _ in range(rounds):
                    threads = [threading.Thread(target=burst, args=(100, s)) for s in range(4)]
                    for t in threads:
                        t.start()
                    for t in threads:
                        t.join()
                return rounds * 400 / (time.perf_counter() - start)

            hammer(1)
            rss = _rss_mb()
            steps, t0 = viewer.steps, time.perf_counter()
            rate = hammer(3)
            elapsed = time.perf_counter() - t0
            assert rate > 100  # hundreds of commands a second
            sim_rate = (viewer.steps - steps) / elapsed
            assert sim_rate > 0.5 / viewer.sim.control_dt, (sim_rate, viewer.paused, viewer.status)  # near its 30 Hz
            pages[0].close()  # an abrupt disconnect while the others stay open
            pages[1].context.close()
            viewer.set_commands(task="knock over the navy block", skill="spin in place")
            assert _wait(lambda: viewer.controller.current()[:3] == ("strike", "blue", "spin in place"))
            page = pages[2]  # the page left open shows the last command (its skill names it)
            page.get_by_text("spin in place", exact=False).first.wait_for(timeout=30000)
            fresh = browser.new_page()  # a page opened after all of it shows the same
            fresh.goto(f"http://127.0.0.1:{viewer.port}")
            fresh.get_by_text("spin in place", exact=False).first.wait_for(timeout=90000)
            hammer(3)
            assert _rss_mb() - rss < 60  # flat: no growth with the commands sent
            steps = viewer.steps
            assert _wait(lambda: viewer.steps > steps + 10)  # and still simulating
            browser.close()
    finally:
        viewer.close()


def _launch(p):
    return p.chromium.launch(executable_path=chromium, headless=True,
                             args=["--no-sandbox", "--use-gl=swiftshader", "--enable-unsafe-swiftshader"])


def _character_pixels(viewer, page):
    """Where the page draws the character: the frame paused, a screenshot with the character and
    one without; -> (pixels that differ, their centre as a share of the width and height)."""
    import io

    import imageio.v3 as iio
    import numpy as np

    viewer.paused = True
    steps = viewer.steps
    time.sleep(0.3)
    assert viewer.steps <= steps + 1
    time.sleep(0.7)  # the page has drawn the last pose
    shown = iio.imread(io.BytesIO(page.screenshot()))[..., :3].astype(int)
    viewer.character_node.visible = False
    time.sleep(1.0)
    hidden = iio.imread(io.BytesIO(page.screenshot()))[..., :3].astype(int)
    viewer.character_node.visible = True
    viewer.paused = False
    rows, cols = np.nonzero(np.abs(shown - hidden).max(axis=-1) > 24)
    if len(rows) == 0:
        return 0, (None, None)
    return len(rows), (cols.mean() / shown.shape[1], rows.mean() / shown.shape[0])


def test_the_camera_follows_the_character_and_the_target_is_outlined():
    """The shipped location policy jogs to a block 14 m away (behind the first view's camera);
    the character stays drawn near the middle of the page all along, the red block outlined."""
    from playwright.sync_api import sync_playwright

    from padl.control.scene_file import parse_scene
    from padl.control.web import WebViewer

    scene = parse_scene({"blocks": [{"name": "red", "pos": [14.0, 0.0]}, {"name": "blue", "pos": [0.0, 6.0]}]})
    viewer = WebViewer("127.0.0.1", 0, scene=scene).start()
    try:
        with sync_playwright() as p:
            browser = _launch(p)
            page = browser.new_page()
            page.goto(f"http://127.0.0.1:{viewer.port}")
            page.locator("xpath=//*[normalize-space(text())='Task command']/following::input[1]").wait_for(timeout=60000)
            assert _wait(lambda: len(viewer.server.get_clients()) == 1)
            viewer.set_commands(task="go to the red block", skill="jog forward")
            assert viewer.target == "red"
            start = viewer.steps
            seen, distances = [], []
            for after in (30, 150, 300):  # control steps: 1 s, 5 s and 10 s of the run
                assert _wait(lambda: viewer.steps >= start + after, timeout=120)
                assert viewer._highlights["red"].visible and not viewer._highlights["blue"].visible
                seen.append(_character_pixels(viewer, page))
                camera = next(iter(viewer.server.get_clients().values())).camera
                look, pelvis = torch.tensor(camera.look_at), viewer.sim.get_state().root_pos[0].double()
                assert (look[:2] - pelvis[:2]).norm() < 0.5  # looking at the character
                distances.append(float((torch.tensor(camera.position) - look).norm()))
            moved = float(viewer.sim.get_state().root_pos[0, 0])
            assert moved > 6.0, moved  # far from where the first view looks
            assert max(distances) - min(distances) < 0.5, distances  # from about the same distance all along
            for pixels, (x, y) in seen:
                assert pixels > 300, seen
                assert 0.2 < x < 0.8 and 0.2 < y < 0.8, seen
            # a fixed view: the camera stays put and the character leaves it
            viewer.follow_box.value = False
            camera = next(iter(viewer.server.get_clients().values())).camera
            # the page reports its camera back with a delay: the last moves followed land first
            assert _settled(lambda: tuple(camera.look_at)), "the camera went on following"
            look = tuple(camera.look_at)
            where = viewer.sim.get_state().root_pos[0, :2].clone()
            steps = viewer.steps
            assert _wait(lambda: viewer.steps > steps + 45, timeout=60)
            assert (viewer.sim.get_state().root_pos[0, :2] - where).norm() > 0.5  # the character went on
            assert tuple(camera.look_at) == pytest.approx(look, abs=1e-6)  # the camera did not
            browser.close()
    finally:
        viewer.close()


def test_the_status_line_tells_done_refusals_and_a_new_scene():
    from playwright.sync_api import sync_playwright

    from padl.control.web import RING, WebViewer

    viewer = WebViewer("127.0.0.1", 0).start()
    try:
        with sync_playwright() as p:
            browser = _launch(p)
            page = browser.new_page()
            page.goto(f"http://127.0.0.1:{viewer.port}")
            task_box = page.locator("xpath=//*[normalize-space(text())='Task command']/following::input[1]")
            task_box.wait_for(timeout=60000)
            shown = []  # every status line the page was sent
            real = viewer._set_status
            viewer._set_status = lambda text: (shown.append(text), real(text))
            task_box.fill("turn to face the blue block")
            task_box.press("Enter")
            page.get_by_text("done after", exact=False).first.wait_for(timeout=60000)  # the facing policy turned
            assert viewer.outcome == "done"
            facing = [i for i, text in enumerate(shown) if "task: **facing**" in text]
            done = [i for i in facing if "**done**" in shown[i]]
            assert facing and done and facing[0] < done[0]  # first the reading alone, then "done" with it
            skill_box = page.locator("xpath=//*[normalize-space(text())='Skill command']/following::input[1]")
            skill_box.fill("fly to the moon")
            skill_box.press("Enter")
            page.get_by_text("no clip is like", exact=False).first.wait_for(timeout=20000)
            assert viewer.controller.skill_command is None and "walk forward" in viewer.status
            # a new scene from the page: a shipped scene file, then the ring turned by a seed
            assert "halfway" in viewer.scene_files
            viewer.scene_dropdown.value = "halfway"
            page.get_by_role("button", name="New scene").click()
            assert _wait(lambda: viewer.scene.names == ["red", "blue"], timeout=30)
            assert list(viewer.sim.object_names) == ["red", "blue"] and viewer.controller.task_command is None
            page.get_by_text("waiting for a task command", exact=False).first.wait_for(timeout=20000)
            first = viewer.sim.get_state().object_pos[0, 0].clone()
            viewer.new_scene(RING, 7)
            assert len(viewer.scene.names) == 5
            assert not (viewer.sim.get_state().object_pos[0, 0] - first).abs().max() < 1e-3
            steps = viewer.steps
            assert _wait(lambda: viewer.steps > steps + 5)  # simulating the new scene
            browser.close()
    finally:
        viewer.close()
