"""The live viewer end to end: a headless Chromium opens the page, types commands, and the
parsed task shown and the character's policy change."""

import shutil
import time

import pytest

chromium = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(chromium is None, reason="Debian chromium is not installed (make setup installs it)")


def _wait(predicate, timeout=20.0):
    end = time.time() + timeout
    while time.time() < end:
        if predicate():
            return True
        time.sleep(0.1)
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
            assert sim_rate > 0.5 / viewer.sim.control_dt, sim_rate  # still stepping near its 30 Hz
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
