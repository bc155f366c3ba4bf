#!/usr/bin/env python3
"""Viewers at once on a running `autopilot sim --goal ...`: N Foxglove WebSocket clients (one of
them slow: it subscribes to every channel and never reads) and N delivery pages in one headless
Chromium, until the sim ends its mission and closes the servers. Every reading client must get
the robot's pose and the camera's images the whole way; every page must show the robot driving
and its position moving. Prints one line per viewer.

    viewer_load_check.py WS_URL WEB_URL [--clients N] [--pages N] [--chromium PATH]
                         [--seconds S]

Exit 0 when every viewer saw what it should."""
import argparse
import asyncio
import json
import os
import signal
import struct
import sys
import time
import urllib.request

import websockets

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from web_page_check import Page, start_chromium, stop_chromium  # noqa: E402

MUST_SEE = ["POSE_ESTIMATE", "/estimate", "/scan", "/tf", "/camera/image"]


async def foxglove_client(url, slow, deadline):
    """Subscribes to everything; reads (or, slow, never reads) until the server closes."""
    got = {}
    async with websockets.connect(url, subprotocols=["foxglove.websocket.v1"], max_size=None,
                                  max_queue=1 if slow else 64) as ws:
        json.loads(await ws.recv())  # serverInfo
        adv = json.loads(await ws.recv())
        topics = {c["id"]: c["topic"] for c in adv["channels"]}
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": i, "channelId": c} for i, c in enumerate(topics)]}))
        subscription_topic = {i: topics[c] for i, c in enumerate(topics)}
        if slow:
            await ws.wait_closed()
            return got
        while asyncio.get_running_loop().time() < deadline:
            try:
                m = await asyncio.wait_for(ws.recv(), timeout=1.0)
            except asyncio.TimeoutError:
                continue
            except websockets.ConnectionClosed:
                break
            if isinstance(m, str):
                continue
            _op, sub, _t = struct.unpack_from("<BIQ", m, 0)
            topic = subscription_topic.get(sub, "?")
            got[topic] = got.get(topic, 0) + 1
    return got


async def page_watch(page_ws, url, index, stop, deadline):
    """One delivery page: loads, connects, shows the robot driving and moving."""
    async with websockets.connect(page_ws, max_size=None) as ws:
        p = Page(ws)
        await p.open_phone(url=url)
        left = lambda: max(1.0, deadline - time.time())  # noqa: E731
        await p.until("document.querySelectorAll('[data-place]').length", left(),
                      f"page {index}: the site's places")
        # Live data only comes over the page's WebSocket (the message line may say something
        # else by then: this run takes no goals from the web).
        await p.until("document.getElementById('mission').textContent != '-'", left(),
                      f"page {index}: the live connection")
        await p.until("document.getElementById('mission').textContent.startsWith('driving') && "
                      "parseFloat(document.getElementById('speed').textContent) > 0.2", left(),
                      f"page {index}: the robot driving")
        first = await p.js("document.getElementById('position').textContent")
        positions = {first}
        while not stop.is_set() and time.time() < deadline:
            positions.add(await p.js("document.getElementById('position').textContent"))
            await asyncio.sleep(0.5)
        mission = await p.js("document.getElementById('mission').textContent")
        return len(positions), mission


async def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("ws_url")
    ap.add_argument("web_url")
    ap.add_argument("--clients", type=int, default=5)
    ap.add_argument("--pages", type=int, default=5)
    ap.add_argument("--chromium", default="chromium-headless-shell")
    ap.add_argument("--seconds", type=float, default=240.0)
    a = ap.parse_args()
    deadline = time.time() + a.seconds
    loop_deadline = asyncio.get_running_loop().time() + a.seconds
    browser, port = start_chromium(a.chromium)
    failures = []
    try:
        if port is None:
            print("FAIL: chromium did not start")
            return 1
        base = f"http://127.0.0.1:{port}"
        pages = [t["webSocketDebuggerUrl"]
                 for t in json.load(urllib.request.urlopen(f"{base}/json/list"))
                 if t["type"] == "page"][:1]
        while len(pages) < a.pages:
            req = urllib.request.Request(f"{base}/json/new?about:blank", method="PUT")
            pages.append(json.load(urllib.request.urlopen(req))["webSocketDebuggerUrl"])
        stop = asyncio.Event()
        clients = [asyncio.create_task(foxglove_client(a.ws_url, i == 0, loop_deadline))
                   for i in range(a.clients)]
        watchers = [asyncio.create_task(page_watch(ws, a.web_url, i, stop, deadline))
                    for i, ws in enumerate(pages)]
        # The sim ends its mission and closes its servers: the clients' connections end.
        results = await asyncio.gather(*clients, return_exceptions=True)
        stop.set()
        seen = await asyncio.gather(*watchers, return_exceptions=True)
        for i, r in enumerate(results):
            if isinstance(r, Exception):
                failures.append(f"client {i}: {r!r}")
                continue
            if i == 0:
                print("client 0 (slow, never reads): connected until the end")
                continue
            missing = [t for t in MUST_SEE if r.get(t, 0) == 0]
            print(f"client {i}: {sum(r.values())} messages on {len(r)} topics; "
                  f"POSE_ESTIMATE {r.get('POSE_ESTIMATE', 0)}, /camera/image "
                  f"{r.get('/camera/image', 0)}")
            if missing:
                failures.append(f"client {i}: nothing on {missing}")
        for i, r in enumerate(seen):
            if isinstance(r, Exception):
                failures.append(f"page {i}: {r}")
                continue
            positions, mission = r
            print(f"page {i}: robot driving, {positions} positions shown, last mission '{mission}'")
            if positions < 3:
                failures.append(f"page {i}: the position hardly moved ({positions} values)")
    finally:
        stop_chromium(browser)
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))  # so the browser is killed too
    sys.exit(asyncio.run(main()))
