"""The report in a real browser: headless Chromium (Debian's `chromium` package) driven by
Selenium through Debian's `chromedriver` (`chromium-driver`, the same build as the browser).

The report is the one the session's end-to-end run made (tests/conftest.py). Checked: no
console errors, no request leaves the file (self-contained), every <img> decoded with a
non-zero natural size and shown with a non-zero size, every internal link (href="#...")
resolves to an element, and the report prints. Screenshots (first screen 1280x800, the whole
page) and the printed PDF are saved under test-artifacts/ (git-ignored; ``STICKSLIP_ARTIFACTS``
moves it).

Without a browser the test is skipped, except under CI=true, where it fails: CI (.ci/run,
`make test`) installs the browser, so a missing one there is a broken set-up, not a reason to
pass.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
from pathlib import Path

import pytest
from conftest import REPO

CHROMIUM = os.environ.get("STICKSLIP_CHROMIUM", "/usr/bin/chromium")
CHROMEDRIVER = os.environ.get("STICKSLIP_CHROMEDRIVER", "/usr/bin/chromedriver")
ARTIFACTS = Path(os.environ.get("STICKSLIP_ARTIFACTS", REPO / "test-artifacts"))
WINDOW = (1280, 800)

#: The flags the closed network needs (without the background-networking ones Chromium keeps
#: trying to reach its services), plus headless operation as root.
CHROMIUM_FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-dev-shm-usage",
    f"--window-size={WINDOW[0]},{WINDOW[1]}",
)


def _unavailable() -> str | None:
    """Why the browser test cannot run here, or None."""
    missing = [path for path in (CHROMIUM, CHROMEDRIVER) if not shutil.which(path)]
    if missing:
        return (f"{' and '.join(missing)} not found: install Debian's chromium and "
                "chromium-driver (`make test` does so as root)")
    try:
        import selenium  # noqa: F401
    except ImportError:
        return "selenium is not installed: pip install -e '.[test]'"
    return None


@pytest.fixture(scope="session")
def browser_available() -> None:
    """Skip (or, under CI=true, fail) before the report is made if there is no browser."""
    reason = _unavailable()
    if reason is None:
        return
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(f"CI=true and the browser test cannot run: {reason}")
    pytest.skip(reason)


@pytest.fixture
def driver(browser_available, tmp_path):
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for flag in CHROMIUM_FLAGS:
        options.add_argument(flag)
    options.add_argument(f"--user-data-dir={tmp_path / 'profile'}")
    options.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
    service = Service(executable_path=CHROMEDRIVER, log_output=str(tmp_path / "chromedriver.log"))
    chrome = webdriver.Chrome(options=options, service=service)
    chrome.set_page_load_timeout(60)
    # The viewport itself 1280x800 (--window-size counts the window's frame too).
    chrome.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {
        "width": WINDOW[0], "height": WINDOW[1], "deviceScaleFactor": 1, "mobile": False})
    try:
        yield chrome
    finally:
        chrome.quit()


#: Every <img>: whether it decoded, its natural and its displayed size; a hidden one (inside a
#: closed <details>, say) has no displayed size and is not expected to.
IMAGES_JS = """
return Array.from(document.images).map((img, i) => {
  const box = img.getBoundingClientRect();
  return {index: i, alt: img.alt, complete: img.complete,
          natural: [img.naturalWidth, img.naturalHeight], shown: [box.width, box.height],
          visible: img.checkVisibility ? img.checkVisibility() : img.offsetParent !== null};
});
"""

#: Every internal link: its target and whether an element with that id (or name) exists.
LINKS_JS = """
return Array.from(document.querySelectorAll('a[href^="#"]')).map(a => {
  const id = decodeURIComponent(a.getAttribute('href').slice(1));
  return {href: a.getAttribute('href'), text: a.textContent.trim().slice(0, 60),
          found: id === '' || document.getElementById(id) !== null
                 || document.getElementsByName(id).length > 0};
});
"""

#: Where the target of the link ``arguments[0]`` lies, relative to the top of the window [px].
TARGET_TOP_JS = """
const id = decodeURIComponent(arguments[0].getAttribute('href').slice(1));
const el = id && (document.getElementById(id) || document.getElementsByName(id)[0]);
return el ? el.getBoundingClientRect().top : null;
"""


@pytest.mark.slow
def test_report_in_a_real_browser(driver, e2e_run):
    report = e2e_run.workdir / "reports" / "report.html"
    url = report.resolve().as_uri()
    driver.get(url)
    assert driver.execute_script("return document.readyState") == "complete"
    assert driver.title == e2e_run.config["report"]["title"]

    # Screenshots first, so that a failure below still leaves them behind.
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    assert driver.save_screenshot(str(ARTIFACTS / "report-first-screen.png"))
    shot = driver.execute_cdp_cmd(
        "Page.captureScreenshot", {"format": "png", "captureBeyondViewport": True}
    )
    (ARTIFACTS / "report-full-page.png").write_bytes(base64.b64decode(shot["data"]))

    # Figures: every one decoded (an inline PNG that does not decode has natural size 0).
    images = driver.execute_script(IMAGES_JS)
    assert len(images) >= 3, images
    broken = [i for i in images if not i["complete"] or min(i["natural"]) <= 0]
    assert not broken, f"images not rendered: {broken}"
    unseen = [i for i in images if i["visible"] and min(i["shown"]) <= 0]
    assert not unseen, f"visible images drawn with zero size: {unseen}"

    # Internal links: each resolves, and following one moves the page to its target.
    links = driver.execute_script(LINKS_JS)
    assert links, "the report has no internal links (table of contents)"
    dangling = [link for link in links if not link["found"]]
    assert not dangling, f"links to no element: {dangling}"
    # The visible link whose target lies lowest on the page: clicking it must scroll there.
    driver.execute_script("window.scrollTo(0, 0)")
    anchor, target, depth = max(
        ((a, a.get_attribute("href").split("#", 1)[1], driver.execute_script(TARGET_TOP_JS, a))
         for a in driver.find_elements("css selector", 'a[href^="#"]') if a.is_displayed()),
        key=lambda item: item[2] if item[2] is not None else -1,
    )
    assert depth is not None and depth > WINDOW[1], "no internal link leads below the first screen"
    anchor.click()
    assert driver.execute_script("return location.hash") == f"#{target}"
    assert driver.execute_script("return window.scrollY") > 0
    top = driver.execute_script(TARGET_TOP_JS, anchor)
    assert -2 <= top < WINDOW[1], (target, top)

    # It prints (the report is meant to be printable).
    pdf = base64.b64decode(driver.print_page())
    assert pdf.startswith(b"%PDF")
    (ARTIFACTS / "report.pdf").write_bytes(pdf)

    # No console errors, and nothing requested but the file itself and inline data.
    console = driver.get_log("browser")
    errors = [entry for entry in console if entry["level"] == "SEVERE"]
    assert not errors, f"console errors: {errors}"
    requests = []
    for entry in driver.get_log("performance"):
        message = json.loads(entry["message"])["message"]
        if message["method"] == "Network.requestWillBeSent":
            requests.append(message["params"]["request"]["url"])
    assert url in requests, requests
    # (What the browser's own start page loaded before the report is not the report's.)
    outside = [r for r in requests[requests.index(url):] if not r.startswith(("data:", url))]
    assert not outside, f"the report requested {outside}"
