"""The operator console in a real headless browser (Debian's chromium and chromium-driver,
PyPI selenium), driving a running `teleop console`:

    python3 console_browser.py http://ADDR OUT.json SCREENSHOT.png

1. opens the page and waits for its state stream;
2. steps the hand target with the arrow key five times (5 mm each, 0.6 s apart: the page
   measures the display latency of each step, from the key to the first frame that draws the
   master's tool moved 0.5 mm toward it);
3. drags the target on the top view 2.5 cm further along +x (5 cm in all);
4. after 3 s holds the space bar (the clutch) and drags the target 3 cm further, holds 2 s,
   releases the space bar;
5. sets the latency slider to 200 ms and waits 5 s; picks tdpa in the passivity list and waits
   2 s for both stations' statuses to say so, with the record button pressed before and after
   (one recording);
6. sends a malformed message and an out-of-range channel through the page's socket, and opens
   a second socket (a second tab) whose target must be refused;
7. saves a screenshot.
Writes the run's time of each step (the newest measurement's stamp the page has) and the page's figures (frame rate, latencies, errors) to
OUT.json; the test reads the run's trace against them."""
import json
import sys
import time

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys
from selenium.webdriver.support.ui import Select

STATS = ("return window.consoleStats && {states: consoleStats.states, frames: consoleStats.frames, "
         "fps: consoleStats.fps, latencies: consoleStats.latencies, errors: consoleStats.errors, "
         "target: consoleStats.target, operator: consoleStats.state && consoleStats.state.operator}")
TARGET_PX = ("const s = consoleStats.state; "
             "return consoleView.toPx('top', s.anchor.map((c, k) => c + consoleStats.target[k]))")


def drag_x(d, el, metres, scale):
    """Press on the target's cross in the top view and move it `metres` along +x."""
    tgt = d.execute_script(TARGET_PX)
    r = el.rect
    a = ActionChains(d).move_to_element_with_offset(el, int(tgt[0] - r["width"] / 2), int(tgt[1] - r["height"] / 2))
    a = a.click_and_hold()
    step = round(metres * scale / 5)
    for _ in range(5):
        a = a.move_by_offset(step, 0).pause(0.1)
    a.release().perform()


def run_t(d):
    return d.execute_script("return consoleStats.state.t")


def main():
    url, out_path, shot = sys.argv[1], sys.argv[2], sys.argv[3]
    opts = webdriver.ChromeOptions()
    for a in ["--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--window-size=1400,1000"]:
        opts.add_argument(a)
    opts.binary_location = "/usr/bin/chromium"
    d = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=opts)
    out = {"steps": {}}
    try:
        deadline = time.time() + 90  # the launcher may first bring the binaries up to date
        while True:
            try:
                d.get(url)
                if d.execute_script("return !!window.consoleStats"):
                    break
            except Exception:
                pass
            if time.time() > deadline:
                raise RuntimeError(f"no console page at {url}")
            time.sleep(0.5)
        while (d.execute_script(STATS) or {}).get("states", 0) < 20:
            if time.time() > deadline:
                raise RuntimeError("no state from the console")
            time.sleep(0.2)
        time.sleep(3)  # the arms settle where they start
        top = d.find_element(By.ID, "top")
        scale = d.execute_script("return consoleView.scale")
        out["steps"]["arrows"] = run_t(d)
        for _ in range(5):
            # to the focused page, no click (a click would land on a view and move the target)
            ActionChains(d).send_keys(Keys.ARROW_RIGHT).perform()
            time.sleep(0.6)
        out["steps"]["drag"] = run_t(d)
        drag_x(d, top, 0.025, scale)
        out["target_after_drag"] = d.execute_script(STATS)["target"]
        time.sleep(3)
        out["steps"]["clutch_on"] = run_t(d)
        ActionChains(d).key_down(Keys.SPACE).perform()
        time.sleep(0.3)
        drag_x(d, top, 0.03, scale)
        time.sleep(2)
        out["steps"]["clutch_off"] = run_t(d)
        ActionChains(d).key_up(Keys.SPACE).perform()
        out["target_after_clutch"] = d.execute_script(STATS)["target"]
        time.sleep(3)
        out["steps"]["delay"] = run_t(d)
        d.execute_script("const e = document.getElementById('lat'); e.value = 200; e.dispatchEvent(new Event('input'))")
        time.sleep(5)
        out["pose_age_ms"] = d.execute_script("return consoleStats.state.pose_age_ms")
        out["channel"] = d.execute_script("return consoleStats.state.channel")
        out["steps"]["record_on"] = run_t(d)
        d.find_element(By.ID, "rec").click()
        time.sleep(0.5)
        out["steps"]["passivity"] = run_t(d)
        Select(d.find_element(By.ID, "pc")).select_by_value("tdpa")
        time.sleep(2)
        out["passivity"] = d.execute_script("return consoleStats.state.passivity")
        d.find_element(By.ID, "rec").click()
        time.sleep(0.3)
        out["steps"]["record_off"] = run_t(d)
        out["recording"] = d.execute_script("return consoleStats.state.recording")
        d.execute_script("ws.send('{nope'); ws.send(JSON.stringify({op: 'channel', latency_ms: -5, jitter_ms: 0, loss: 0}))")
        # a second tab (a second socket): it watches, its target is refused
        d.execute_script("""
            window.second = {states: 0, operator: null, errors: []};
            const w2 = new WebSocket('ws://' + location.host + '/ws');
            w2.onmessage = (ev) => { const m = JSON.parse(ev.data);
                if (m.op === 'state') { second.states++; second.operator = m.operator; }
                if (m.op === 'error') second.errors.push(m.message); };
            w2.onopen = () => setTimeout(() => w2.send(JSON.stringify({op: 'target', p: [0.2, 0, 0]})), 300);
            window.w2 = w2;""")
        time.sleep(1.5)
        out["second_tab"] = d.execute_script("w2.close(); return second")
        time.sleep(0.5)
        out["steps"]["end"] = run_t(d)
        out["stats"] = d.execute_script(STATS)
        d.save_screenshot(shot)
    finally:
        d.quit()
    json.dump(out, open(out_path, "w"), indent=1)
    s = out["stats"]
    print(json.dumps({"fps": s["fps"], "frames": s["frames"], "states": s["states"],
                      "latencies_ms": s["latencies"], "errors": s["errors"]}))


if __name__ == "__main__":
    main()
