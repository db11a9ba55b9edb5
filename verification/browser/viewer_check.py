"""The motion viewer in a real browser: headless Chromium loads the motion.html of a run,
steps its time slider to several times, takes screenshots, and checks that the page threw no
errors, that it has as many frames as the trace thinned by the viewer's rule, and that the
drawn pelvis sits where the trace's pelvis height puts it, by the scale the page states.

    python viewer_check.py RUN_DIR SCREENSHOT_DIR

RUN_DIR holds trace.csv and motion.html (`synmove run ... --out RUN_DIR`). Exits non-zero
with a message on the first failed check.
"""

import csv
import math
import pathlib
import sys
import tempfile

from selenium import webdriver
from selenium.webdriver.chrome.service import Service

MAX_FPS = 60.0  # src/report/view.rs, MAX_FPS
PIXEL_TOLERANCE = 1.0  # positions are stored in whole millimetres: 0.25 px at 250 px/m


def fail(msg):
    print(f"viewer check FAILED: {msg}", file=sys.stderr)
    sys.exit(1)


def read_trace(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    names = [h.rsplit(" [", 1)[0] for h in rows[0]]
    data = [[float(x) for x in r] for r in rows[1:] if r]
    return names, data


def frame_rows(times):
    """The viewer's thinning: every stride-th sample, stride = ceil(rate / 60), and the last."""
    n = len(times)
    if n < 2:
        return list(range(n))
    span = times[-1] - times[0]
    rate = (n - 1) / span if span > 0 else MAX_FPS
    stride = max(1, math.ceil(rate / MAX_FPS - 1e-9))
    rows = list(range(0, n, stride))
    if rows[-1] != n - 1:
        rows.append(n - 1)
    return rows


def main():
    if len(sys.argv) != 3:
        fail("usage: viewer_check.py RUN_DIR SCREENSHOT_DIR")
    run_dir, shots = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    shots.mkdir(parents=True, exist_ok=True)
    names, data = read_trace(run_dir / "trace.csv")
    times = [r[0] for r in data]
    pz = names.index("pelvis.z")
    px = names.index("pelvis.x")
    expected = frame_rows(times)
    html = (run_dir / "motion.html").resolve()

    opts = webdriver.ChromeOptions()
    opts.binary_location = "/usr/bin/chromium"
    profile = tempfile.mkdtemp(prefix="synmove-chromium-")
    for a in ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
              "--disable-background-networking", "--disable-component-update", "--disable-sync",
              "--disable-dev-shm-usage", f"--user-data-dir={profile}", "--window-size=1360,960"]:
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    driver = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
    try:
        driver.set_page_load_timeout(60)
        driver.get(html.as_uri())
        ready = driver.execute_script("return !!window.synmoveViewer;")
        if not ready:
            fail("the page defines no window.synmoveViewer")
        frames = driver.execute_script("return window.synmoveViewer.frames;")
        if frames != len(expected):
            fail(f"{frames} frames drawn, the trace thinned to {MAX_FPS:.0}/s gives {len(expected)}")
        page_times = driver.execute_script("return window.synmoveViewer.times;")
        for f, r in enumerate(expected):
            if abs(page_times[f] - times[r]) > 1e-6:
                fail(f"frame {f} is at t = {page_times[f]} s, the trace row {r} at {times[r]} s")
        g = driver.execute_script("return window.synmoveViewer.geometry;")
        side = next(p for p in g["panels"] if p["view"] == "side")
        picks = sorted({0, frames // 3, (2 * frames) // 3, frames - 1})
        if len(picks) < 3:
            fail(f"a run of {frames} frames is too short to step to three times")
        worst = 0.0
        for f in picks:
            # Step the slider as a user does: set its value, dispatch an input event.
            driver.execute_script(
                "var s = document.getElementById('slider'); s.value = String(arguments[0]);"
                "s.dispatchEvent(new Event('input', {bubbles: true}));", f)
            shown = driver.execute_script("return window.synmoveViewer.frame();")
            if shown != f:
                fail(f"the slider was set to frame {f}, the page shows frame {shown}")
            label = driver.find_element("id", "time").text
            t = times[expected[f]]
            if f"{t:.2f}" not in label:
                fail(f"the time label `{label}` does not show t = {t:.2f} s")
            pix = driver.execute_script("return window.synmoveViewer.pelvisPixel();")
            z, x = data[expected[f]][pz], data[expected[f]][px]
            want_y = g["topPx"] + (g["zTop"] - z) * g["scale"]
            want_x = side["x0"] + g["panelW"] / 2 + (x - side["centre"]) * g["scale"]
            for view in ("front", "side"):
                dy = abs(pix[view]["y"] - want_y)
                worst = max(worst, dy)
                if dy > PIXEL_TOLERANCE:
                    fail(f"t = {t} s, {view} view: pelvis drawn at y = {pix[view]['y']:.2f} px, "
                         f"the trace's z = {z:.4f} m puts it at {want_y:.2f} px")
            dx = abs(pix["side"]["x"] - want_x)
            if dx > PIXEL_TOLERANCE:
                fail(f"t = {t} s, side view: pelvis drawn at x = {pix['side']['x']:.2f} px, "
                     f"the trace's x = {x:.4f} m puts it at {want_x:.2f} px")
            shot = shots / f"viewer-frame{f:05d}.png"
            if not driver.save_screenshot(str(shot)):
                fail(f"cannot save the screenshot {shot}")
            print(f"t = {t:7.3f} s: pelvis z = {z:.4f} m drawn within {dy:.2f} px; {shot}")
        # Play a moment too: the animation loop must run without errors.
        driver.execute_script("window.synmoveViewer.setFrame(0); window.synmoveViewer.play();")
        driver.execute_script("return new Promise(function (r) { setTimeout(r, 300); });")
        driver.execute_script("window.synmoveViewer.pause();")
        errors = driver.execute_script("return window.synmoveViewer.errors;")
        logs = [e for e in driver.get_log("browser") if e.get("level") == "SEVERE"]
        if errors or logs:
            fail(f"the page reported errors: {errors} {logs}")
    finally:
        driver.quit()
    print(f"viewer check passed: {frames} frames, {len(picks)} slider times, "
          f"pelvis within {worst:.2f} px (tolerance {PIXEL_TOLERANCE} px), no page errors")


if __name__ == "__main__":
    main()
