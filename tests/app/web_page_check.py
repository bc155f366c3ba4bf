#!/usr/bin/env python3
"""The delivery page in headless Chromium (Debian's chromium-headless-shell), driven over the
Chrome DevTools Protocol (Python websockets), at a phone's screen width, as a user would: the
page loads the site's places; a tap on a place without the operator's token is refused; with the
token it is sent and the robot arrives; a second goal from the search box, and the STOP button
stops the robot on its way. Screenshots go to OUT_DIR.

    web_page_check.py URL TOKEN OUT_DIR [--chromium PATH]

Exit 0 when every step held; each step prints one line."""
import argparse
import asyncio
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

import websockets


class Page:
    def __init__(self, ws):
        self.ws, self.next_id, self.events = ws, 0, []

    async def call(self, method, **params):
        self.next_id += 1
        my = self.next_id
        await self.ws.send(json.dumps({"id": my, "method": method, "params": params}))
        while True:
            m = json.loads(await self.ws.recv())
            if m.get("id") == my:
                if "error" in m:
                    raise RuntimeError(f"{method}: {m['error']}")
                return m.get("result", {})
            self.events.append(m)
            if m.get("method") == "Page.javascriptDialogOpening":  # the user says yes
                await self.ws.send(json.dumps({"id": 0, "method": "Page.handleJavaScriptDialog",
                                               "params": {"accept": True}}))

    async def open_phone(self, url):
        """Loads `url` at a phone's screen size (412x860, touch)."""
        await self.call("Page.enable")
        await self.call("Runtime.enable")
        await self.call("Emulation.setDeviceMetricsOverride", width=412, height=860,
                        deviceScaleFactor=1, mobile=True)
        await self.call("Page.navigate", url=url)

    async def js(self, expression):
        r = await self.call("Runtime.evaluate", expression=expression, awaitPromise=True,
                            returnByValue=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expression[:60]}...: {r['exceptionDetails'].get('exception', {}).get('description', r['exceptionDetails'])}")
        return r.get("result", {}).get("value")

    async def until(self, expression, seconds, what):
        deadline = time.time() + seconds
        while time.time() < deadline:
            v = await self.js(expression)
            if v:
                return v
            await asyncio.sleep(0.3)
        raise RuntimeError(f"timed out: {what}")

    async def tap(self, selector):
        """A tap where the element is on screen: the real input path (Input.dispatchMouseEvent)."""
        box = await self.js("(() => { const r = document.querySelector(" + json.dumps(selector) +
                            ").getBoundingClientRect(); return [r.x + r.width / 2, "
                            "r.y + r.height / 2]; })()")
        for kind in ("mousePressed", "mouseReleased"):
            await self.call("Input.dispatchMouseEvent", type=kind, x=box[0], y=box[1],
                            button="left", clickCount=1)

    async def screenshot(self, path):
        import base64
        r = await self.call("Page.captureScreenshot", format="png")
        with open(path, "wb") as f:
            f.write(base64.b64decode(r["data"]))


def start_chromium(chromium):
    """Headless Chromium on a free DevTools port: (process, port), port None if it did not
    start. Its own process group, its output to a file: every process of it is killed at the
    end (stop_chromium), and none blocks on a pipe nobody reads."""
    profile = tempfile.mkdtemp()
    log_path = os.path.join(profile, "chromium.log")
    with open(log_path, "w") as log:
        browser = subprocess.Popen(
            [chromium, "--no-sandbox", "--disable-gpu", "--remote-debugging-port=0",
             f"--user-data-dir={profile}", "--window-size=412,860", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=log, start_new_session=True)
    for _ in range(200):
        with open(log_path) as f:
            m = re.search(r"DevTools listening on ws://[^:]+:(\d+)/", f.read())
        if m:
            return browser, m.group(1)
        time.sleep(0.05)
    return browser, None


def stop_chromium(browser):
    try:
        os.killpg(browser.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    browser.wait()


async def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("url")
    ap.add_argument("token")
    ap.add_argument("out")
    ap.add_argument("--chromium", default="chromium-headless-shell")
    a = ap.parse_args()
    browser, port = start_chromium(a.chromium)
    try:
        if port is None:
            print("FAIL: chromium did not start")
            return 1
        targets = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list"))
        page_ws = next(t["webSocketDebuggerUrl"] for t in targets if t["type"] == "page")
        async with websockets.connect(page_ws, max_size=None) as ws:
            p = Page(ws)
            await p.open_phone(url=a.url)
            n = await p.until("document.querySelectorAll('[data-place]').length", 20,
                              "the site's places on the map")
            print(f"page: {n} places on the map")
            await p.until("document.getElementById('message').textContent == 'Connected'", 20,
                          "the live connection")
            await p.until("document.getElementById('mission').textContent != '-'", 30,
                          "the mission state")
            await p.screenshot(os.path.join(a.out, "page-loaded.png"))

            sel = "[data-place='Main Building']"
            await p.tap(sel)
            refused = await p.until("(() => { const m = document.getElementById('message');"
                                    " return m.className == 'refused' && m.textContent; })()", 10,
                                    "the refusal without the token")
            print(f"without the token: {refused}")
            await p.js(f"(() => {{ const t = document.getElementById('token'); t.value = "
                       f"{json.dumps(a.token)}; t.dispatchEvent(new Event('change')); }})()")
            await p.tap(sel)
            sent = await p.until("(() => { const m = document.getElementById('message');"
                                 " return m.textContent.startsWith('Sent') && m.textContent; })()",
                                 10, "the goal sent")
            print(f"with the token: {sent}")
            await p.until("document.getElementById('mission').textContent.startsWith('driving')",
                          60, "the robot driving")
            await p.until("parseFloat(document.getElementById('speed').textContent) > 0.2", 60,
                          "the robot moving")
            await p.screenshot(os.path.join(a.out, "page-driving.png"))
            print("driving: " + await p.js("document.getElementById('eta').textContent") +
                  " to go")
            await p.until("document.getElementById('mission').textContent.startsWith('arrived')",
                          180, "the mission arriving")
            print("arrived: " + await p.js("document.getElementById('position').textContent"))
            await p.screenshot(os.path.join(a.out, "page-arrived.png"))
            # The next delivery, from the search box; stopped on its way.
            await p.js("(() => { const i = document.getElementById('place'); "
                       "i.value = 'Hale Library'; })()")
            await p.tap("#send")
            await p.until("document.getElementById('goal').textContent == 'Hale Library' && "
                          "parseFloat(document.getElementById('speed').textContent) > 0.2", 60,
                          "the robot driving to Hale Library")
            await p.tap("#estop")
            verdict = await p.until(
                "(() => { const v = document.getElementById('verdict').textContent;"
                " return v.includes('e-stop') && v; })()", 20, "the e-stop in the verdict")
            await p.until("parseFloat(document.getElementById('speed').textContent) < 0.05", 20,
                          "the robot standing")
            await p.screenshot(os.path.join(a.out, "page-stopped.png"))
            print(f"STOP: {verdict}, speed " +
                  await p.js("document.getElementById('speed').textContent"))
        return 0
    except RuntimeError as e:
        print("FAIL:", e)
        return 1
    finally:
        stop_chromium(browser)


if __name__ == "__main__":
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))  # so the browser is killed too
    sys.exit(asyncio.run(main()))
