#!/usr/bin/env python3
"""A Foxglove WebSocket client (the `websockets` package) against a running `autopilot sim`:
the server must offer foxglove.websocket.v1, send serverInfo and advertise every LCM channel and
Foxglove's topics with their schemas; the client subscribes to /gnss, /estimate, /scan, /costmap,
/route, /tf, the camera's /camera/image and /camera/road and POSE_ESTIMATE and must receive and
decode each (JSON, valid against the official schema when --schemas and `jsonschema` are there):
/tf must carry the whole frame tree (map, odom, base_link and the sensors' frames), each camera
message a whole JPEG of the configured size. With --slow it also keeps a second
client connected that subscribes to everything and never reads, to show a slow client costs the
others nothing.

With --estop, after that the client publishes (clientPublish) an unsigned OPERATOR_COMMAND, which
the robot must refuse and count, and an e-stop, which must stop it: SAFETY_STATUS then says
"e-stop engaged by foxglove:...".

    foxglove_ws_check.py URL [--schemas DIR] [--slow] [--estop] [--seconds S]"""
import argparse
import asyncio
import base64
import json
import os
import struct
import sys

import websockets

WANTED = ["/gnss", "/estimate", "/scan", "/costmap", "/route", "/tf", "/camera/image",
          "/camera/road", "POSE_ESTIMATE"]
FRAMES = {("map", "odom"), ("odom", "base_link"), ("base_link", "laser"), ("base_link", "gnss"),
          ("base_link", "camera"), ("camera", "camera_optical")}


def jpeg_size(data):
    """(width, height) from a baseline or progressive JPEG's SOF marker; None if not a JPEG."""
    if data[:2] != b"\xff\xd8" or data[-2:] != b"\xff\xd9":
        return None
    i = 2
    while i + 9 < len(data):
        if data[i] != 0xFF:
            return None
        marker = data[i + 1]
        length = struct.unpack(">H", data[i + 2:i + 4])[0]
        if marker in (0xC0, 0xC1, 0xC2):
            h, w = struct.unpack(">HH", data[i + 5:i + 9])
            return w, h
        i += 2 + length
    return None


def content_failures(topic, value, image_size):
    """What is wrong with a decoded message beyond its schema."""
    if topic == "/tf":
        pairs = {(t["parent_frame_id"], t["child_frame_id"]) for t in value["transforms"]}
        if not FRAMES <= pairs:
            return [f"/tf lacks {sorted(FRAMES - pairs)}"]
    if topic.startswith("/camera/"):
        if value["format"] != "jpeg" or value["frame_id"] != "camera_optical":
            return [f"{topic}: format {value['format']} in {value['frame_id']}"]
        size = jpeg_size(base64.b64decode(value["data"]))
        if size is None or (image_size and size != image_size):
            return [f"{topic}: not a {image_size} JPEG: {size}"]
    return []


async def slow_client(url, stop):
    async with websockets.connect(url, subprotocols=["foxglove.websocket.v1"],
                                  max_size=None, max_queue=1) as ws:
        info = json.loads(await ws.recv())
        adv = json.loads(await ws.recv())
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": i, "channelId": c["id"]} for i, c in enumerate(adv["channels"])]}))
        await stop.wait()  # never reads again: its socket fills up


async def estop_check(ws, info, by_topic, deadline):
    """Publishes a forged command and an e-stop; reads SAFETY_STATUS until both show."""
    failures = []
    if "clientPublish" not in info.get("capabilities", []):
        return ["no clientPublish capability"]
    await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
        {"id": 100, "channelId": by_topic["SAFETY_STATUS"]["id"]}]}))
    await ws.send(json.dumps({"op": "advertise", "channels": [
        {"id": 1, "topic": "ESTOP", "encoding": "json", "schemaName": "autopilot.estop_t"},
        {"id": 2, "topic": "OPERATOR_COMMAND", "encoding": "json",
         "schemaName": "autopilot.operator_command_t"}]}))
    forged = {"command": "resume", "argument": "", "counter": 1, "time_us": 0, "hmac": "00" * 32}
    await ws.send(struct.pack("<BI", 1, 2) + json.dumps(forged).encode())
    rejected_before = None
    stopped = refused = False
    while asyncio.get_running_loop().time() < deadline and not (stopped and refused):
        try:
            m = await asyncio.wait_for(ws.recv(), timeout=1.0)
        except asyncio.TimeoutError:
            continue
        if isinstance(m, str):
            continue
        op, sub, _t = struct.unpack_from("<BIQ", m, 0)
        if sub != 100:
            continue
        s = json.loads(m[13:])
        if rejected_before is None:
            rejected_before = s["commands_rejected"]
            await ws.send(struct.pack("<BI", 1, 1) +
                          json.dumps({"engage": True, "source": "ws-test"}).encode())
        if s["commands_rejected"] >= 1:
            refused = True
        if "e-stop engaged by foxglove:ws-test" in s["reason"] and not s["drive_allowed"]:
            stopped = True
    if not refused:
        failures.append("the forged OPERATOR_COMMAND was not counted as rejected")
    if not stopped:
        failures.append("the e-stop did not stop the robot")
    print(f"clientPublish: forged command rejected {refused}, e-stop stopped the robot {stopped}")
    return failures


async def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("url")
    ap.add_argument("--schemas")
    ap.add_argument("--slow", action="store_true")
    ap.add_argument("--estop", action="store_true")
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--image-size", help="WIDTHxHEIGHT of the camera's frames")
    a = ap.parse_args()
    image_size = tuple(int(v) for v in a.image_size.split("x")) if a.image_size else None
    validators = {}
    if a.schemas and os.path.isdir(a.schemas):
        import jsonschema
        for name in os.listdir(a.schemas):
            if name.endswith(".json"):
                with open(os.path.join(a.schemas, name)) as f:
                    validators["foxglove." + name[:-5]] = jsonschema.Draft202012Validator(json.load(f))
    failures = []
    stop = asyncio.Event()
    slow = asyncio.create_task(slow_client(a.url, stop)) if a.slow else None
    async with websockets.connect(a.url, subprotocols=["foxglove.websocket.v1"],
                                  max_size=None) as ws:
        if ws.subprotocol != "foxglove.websocket.v1":
            failures.append(f"subprotocol {ws.subprotocol}")
        info = json.loads(await ws.recv())
        if info.get("op") != "serverInfo":
            failures.append(f"first message is {info.get('op')}, not serverInfo")
        adv = json.loads(await ws.recv())
        if adv.get("op") != "advertise":
            sys.exit("no advertise")
        by_topic = {c["topic"]: c for c in adv["channels"]}
        for c in adv["channels"]:
            if c["encoding"] != "json" or c.get("schemaEncoding") != "jsonschema":
                failures.append(f"{c['topic']}: encoding {c['encoding']}/{c.get('schemaEncoding')}")
            json.loads(c["schema"])
        for t in WANTED + ["SCAN", "GNSS_FIX", "SAFETY_STATUS", "COSTMAP"]:
            if t not in by_topic:
                failures.append(f"{t} not advertised")
        subs = {}
        for i, t in enumerate(WANTED):
            if t in by_topic:
                subs[i] = by_topic[t]
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
            {"id": i, "channelId": c["id"]} for i, c in subs.items()]}))
        got = {}
        last_t = {}
        deadline = asyncio.get_running_loop().time() + a.seconds
        while len(got) < len(subs) and asyncio.get_running_loop().time() < deadline:
            try:
                m = await asyncio.wait_for(ws.recv(), timeout=1.0)
            except asyncio.TimeoutError:
                continue
            if isinstance(m, str):
                continue  # status messages
            op, sub, t_ns = struct.unpack_from("<BIQ", m, 0)
            if op != 1 or sub not in subs:
                failures.append(f"message data op {op} subscription {sub}")
                continue
            c = subs[sub]
            value = json.loads(m[13:])
            if c["schemaName"] in validators:
                errors = list(validators[c["schemaName"]].iter_errors(value))
                if errors:
                    failures.append(f"{c['topic']}: not a {c['schemaName']}: {errors[0].message}")
            failures += content_failures(c["topic"], value, image_size)
            if sub in last_t and t_ns < last_t[sub]:
                failures.append(f"{c['topic']}: time went back")
            last_t[sub] = t_ns
            got[c["topic"]] = got.get(c["topic"], 0) + 1
        for t in subs.values():
            if t["topic"] not in got:
                failures.append(f"nothing on {t['topic']} within {a.seconds} s")
        print(f"{a.url}: {len(adv['channels'])} channels advertised; received "
              f"{dict(sorted(got.items()))}; validated: {sorted(validators) != []}")
        if a.estop:
            failures += await estop_check(ws, info, by_topic, deadline)
    stop.set()
    if slow:
        await slow
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(asyncio.run(main()))
