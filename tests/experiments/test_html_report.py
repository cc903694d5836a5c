"""The browsable HTML report, loaded in a real headless Chromium (Debian's, installed by ``make setup``): no console
error, every picture and link resolves, the player steps through its episode, and the pages stay light."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

CHROMIUM = shutil.which("chromium-headless-shell") or shutil.which("chromium")
DRIVER = shutil.which("chromedriver")


def test_pages_are_accessible_and_light(tiny_benchmark):
    out, _ = tiny_benchmark
    pages = [out / "report" / "index.html", *sorted((out / "report" / "targets").glob("*.html"))]
    assert len(pages) == 4
    for page in pages:
        html = page.read_text()
        assert '<html lang="en">' in html
        assert not re.search(r"<img(?![^>]*\balt=\"[^\"]+\")", html), f"{page.name}: a picture without alt text"
        assert not re.search(r"<th(?=[\s>])(?![^>]*\bscope=)", html), f"{page.name}: a header cell without its scope"
        assert "http://" not in html.replace("http://www.w3.org/2000/svg", "") and "https://" not in html
    # kB per page, not MB: the page, its picture, the style sheet and the player
    shared = sum((out / "report" / n).stat().st_size for n in ("style.css", "player.js"))
    for page in pages[1:]:
        assert page.stat().st_size + page.with_suffix(".png").stat().st_size + shared < 150_000


@pytest.mark.skipif(CHROMIUM is None or DRIVER is None, reason="no Chromium and chromedriver here: run `make setup`")
def test_the_report_opens_in_a_browser_without_errors(tiny_benchmark, tmp_path):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By

    out, _ = tiny_benchmark
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for arg in ("--headless=new", "--no-sandbox", "--disable-gpu", "--window-size=1200,1400"):
        options.add_argument(arg)
    options.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    browser = webdriver.Chrome(options=options, service=Service(DRIVER))
    try:
        index = out / "report" / "index.html"
        browser.get(index.as_uri())
        assert browser.get_log("browser") == []
        links = [a.get_attribute("href") for a in browser.find_elements(By.CSS_SELECTOR, "a[href]")]
        targets = [h for h in links if "/targets/" in h]
        assert len(targets) == 3
        assert browser.save_screenshot(str(tmp_path / "index.png")) and (tmp_path / "index.png").stat().st_size > 10_000
        for page in dict.fromkeys([index.as_uri(), *links]):
            assert page.startswith("file://") and Path(page[len("file://"):].split("#")[0]).is_file(), page
            browser.get(page)
            assert browser.get_log("browser") == [], page
            images = browser.execute_script(
                "return [...document.images, ...document.querySelectorAll('svg image')].map(i => i.tagName === 'IMG'"
                " ? [i.getAttribute('src'), i.complete && i.naturalWidth > 0] : [i.getAttribute('href'), true])")
            for src, loaded in images:
                assert loaded, f"{page}: {src} did not load"
                assert (Path(page[len("file://"):]).parent / src).is_file(), f"{page}: {src}"
        # a target's page plays its episode: the start, then decision by decision
        browser.get(targets[-1])
        status = browser.find_element(By.ID, "status")
        assert status.text.startswith("decision ") and " of " in status.text
        browser.execute_script("const s = document.getElementById('step'); s.value = 0; s.dispatchEvent(new "
                               "Event('input'))")
        assert status.text == "start"
        assert browser.find_element(By.ID, "path").get_attribute("points").count(",") == 1
        browser.find_element(By.ID, "play").click()
        browser.implicitly_wait(0)
        import time

        time.sleep(1.0)
        assert status.text.startswith("decision "), status.text
        assert browser.get_log("browser") == []
    finally:
        browser.quit()


def test_a_broken_replay_is_recorded_again_not_trusted(tiny_benchmark, tmp_path):
    """A replay cut short, of another version, or without its picture reads as none (the run records it again)."""
    from piprl.experiments.replay import load_replay

    out, _ = tiny_benchmark
    good = out / "replays" / "split" / "U7.json"
    assert load_replay(good) is not None and load_replay(good).task == "U7"
    for name, text in (("cut.json", good.read_text()[:100]), ("old.json", good.read_text().replace(
            '"version": 1', '"version": 0')), ("list.json", "[1, 2]")):
        (tmp_path / name).write_text(text)
        shutil.copyfile(good.with_suffix(".png"), (tmp_path / name).with_suffix(".png"))
        assert load_replay(tmp_path / name) is None, name
    (tmp_path / "alone.json").write_text(good.read_text())
    assert load_replay(tmp_path / "alone.json") is None  # no picture beside it
