#!/usr/bin/env python3
"""grasp label's page in a real browser (headless Chromium through chromedriver, python3-selenium): it loads,
a rectangle is drawn with mouse events, a suggestion of the model is accepted with a click, Ctrl+S saves, and
the written pcdNNNNcpos.txt holds the drawn corners and the suggestion's (within 1 px). A screenshot of the page
goes to $GRASP_SCREENSHOT (docs/figures/labelling.png was made so). Exit 77 (skipped) without Chromium, its
driver or selenium; under GRASP_REQUIRE_SHARED=1 (CI) that is a failure."""
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

BINARY = os.environ.get("GRASP_BINARY", "build/grasp")
SOURCE = Path(os.environ.get("GRASP_SOURCE_DIR", Path(__file__).resolve().parents[2]))
MODEL = SOURCE / "models/ginnet_cornell75.safetensors"
JAW = 30  # the page's default jaw size (index.html, #jaw)


def skip(why):
    if os.environ.get("GRASP_REQUIRE_SHARED") == "1":
        print(f"FAIL: GRASP_REQUIRE_SHARED=1 but the browser test cannot run: {why}")
        sys.exit(1)
    print(f"SKIP: {why}")
    sys.exit(77)


def find_browser():
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    driver = shutil.which("chromedriver") or ("/usr/bin/chromedriver" if os.path.exists("/usr/bin/chromedriver") else None)
    if not chromium or not driver:
        skip("chromium and chromium-driver are not installed (apt-get install chromium chromium-driver)")
    try:
        import selenium  # noqa: F401
    except ImportError:
        skip("python3-selenium is not installed (apt-get install python3-selenium)")
    return chromium, driver


def make_folder(root):
    """Two images: 01/pcd0100 labelled, 01/pcd0101 not: real Cornell ones when the shared folder is there."""
    shared = Path(os.environ.get("GRASP_SHARED_DIR", SOURCE.parent / "shared")) / "data/cornell/01"
    folder = root / "data/01"
    folder.mkdir(parents=True)
    if (shared / "pcd0101r.png").exists():
        for name in ["pcd0100r.png", "pcd0100d.tiff", "pcd0100cpos.txt", "pcd0100cneg.txt", "pcd0101r.png", "pcd0101d.tiff"]:
            shutil.copy(shared / name, folder / name)
        return
    subprocess.run([BINARY, "synth", "--out", str(root / "data"), "--n", "2", "--seed", "3", "--folder", "01",
                    "--first-id", "100"], check=True, stdout=subprocess.DEVNULL)
    (folder / "pcd0101cpos.txt").unlink()
    (folder / "pcd0101cneg.txt").unlink(missing_ok=True)


def start_server(root):
    out = open(root / "label_out.txt", "w")
    proc = subprocess.Popen([BINARY, "label", "--data", str(root / "data"), "--checkpoint", str(MODEL), "--port", "0",
                             "--top-k", "3", "--threshold", "0.05"],
                            stdout=out, stderr=subprocess.STDOUT)
    for _ in range(600):
        text = (root / "label_out.txt").read_text()
        m = re.search(r"open (http://127\.0\.0\.1:[0-9]+/)", text)
        if m:
            return proc, m.group(1)
        if proc.poll() is not None:
            raise SystemExit(f"FAIL: grasp label exited {proc.returncode}: {text}")
        time.sleep(0.1)
    raise SystemExit("FAIL: grasp label printed no URL in 60 s")


def read_cpos(path):
    values = [tuple(map(float, line.split())) for line in path.read_text().splitlines() if line.strip()]
    assert len(values) % 4 == 0, values
    return [values[k:k + 4] for k in range(0, len(values), 4)]


def expect_corners(got, want, what):
    for (gx, gy), (wx, wy) in zip(got, want):
        if math.hypot(gx - wx, gy - wy) > 1.0:
            raise SystemExit(f"FAIL: {what}: corners {got}, expected {want} (within 1 px)")


def main():
    chromium, driver_path = find_browser()
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
    from selenium.webdriver.common.keys import Keys
    from selenium.webdriver.support.ui import WebDriverWait

    root = Path(tempfile.mkdtemp(prefix="grasp_browser_"))
    proc = None
    driver = None
    try:
        make_folder(root)
        proc, url = start_server(root)
        options = webdriver.ChromeOptions()
        options.binary_location = chromium
        for arg in ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1400,900",
                    "--force-device-scale-factor=1"]:
            options.add_argument(arg)
        driver = webdriver.Chrome(service=Service(executable_path=driver_path), options=options)
        driver.get(url)
        wait = WebDriverWait(driver, 120)
        wait.until(lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-state") == "ready")
        assert driver.find_element(By.ID, "image-name").text == "01/pcd0101", "opens the first unlabelled image"
        assert "1 labelled · 1 unlabelled" in driver.find_element(By.ID, "counts").text
        wait.until(lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-suggestions"))
        suggestions = driver.execute_script("return state.suggestions.map(s => s.corners)")
        assert suggestions, "the model suggested no grasp"
        first = suggestions[0]
        sx, sy = sum(p[0] for p in first) / 4, sum(p[1] for p in first) / 4

        canvas = driver.find_element(By.ID, "canvas")
        box = driver.execute_script("const b = arguments[0].getBoundingClientRect();"
                                    "return [b.width, b.height, arguments[0].width, arguments[0].height];", canvas)
        scale = box[0] / box[2]

        def offset(x, y):  # image pixel -> offset from the canvas's centre (Selenium 4 moves relative to it)
            return round(x * scale - box[0] / 2), round(y * scale - box[1] / 2)

        # Draw from one jaw side to the other, far from the suggestion.
        x0, x1 = (400, 520) if sx < box[2] / 2 else (100, 220)
        y = 80 if sy > box[3] / 2 else box[3] - 80
        chain = ActionChains(driver)
        chain.move_to_element_with_offset(canvas, *offset(x0, y)).click_and_hold()
        for t in (0.25, 0.5, 0.75, 1.0):
            chain.move_to_element_with_offset(canvas, *offset(x0 + t * (x1 - x0), y))
        chain.release().perform()
        # Accept the strongest suggestion with a click on it.
        ActionChains(driver).move_to_element_with_offset(canvas, *offset(sx, sy)).click().perform()
        origins = driver.execute_script("return state.rects.map(r => r.origin)")
        assert origins == ["drawn", "suggestion"], origins
        ActionChains(driver).key_down(Keys.CONTROL).send_keys("s").key_up(Keys.CONTROL).perform()
        wait.until(lambda d: d.find_element(By.TAG_NAME, "body").get_attribute("data-state") in ("saved", "error"))
        status = driver.find_element(By.ID, "status").text
        assert driver.find_element(By.TAG_NAME, "body").get_attribute("data-state") == "saved", status
        assert "2 labelled · 0 unlabelled" in driver.find_element(By.ID, "counts").text

        rects = read_cpos(root / "data/01/pcd0101cpos.txt")
        assert len(rects) == 2, rects
        expect_corners(rects[0], [(x0, y - JAW / 2), (x1, y - JAW / 2), (x1, y + JAW / 2), (x0, y + JAW / 2)], "drawn")
        expect_corners(rects[1], [tuple(p) for p in first], "accepted suggestion")
        shot = os.environ.get("GRASP_SCREENSHOT") or str(root / "labelling.png")
        driver.save_screenshot(shot)
        print(f"ok: drew {rects[0]}, accepted {rects[1]}, saved; screenshot {shot}; {status}")
    finally:
        if driver:
            driver.quit()
        if proc:
            proc.terminate()
            proc.wait(10)
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
