#!/usr/bin/python3
"""The reference fleet dispatcher: a minimal VDA 5050 2.1 master control for Autopilot robots.
It turns deliveries "FROM -> TO" into orders over MQTT, gives each to the closest idle robot,
follows the robots' state until every delivery is done, and talks to them only through the
standard (the robot's side is `autopilot`'s fleet interface).

  tools/fleet_dispatcher.py [--host H] [--port P] [--cafile CA] [--certfile CRT] [--keyfile KEY]
      [--username USER] [--password-file FILE] [--client-id ID]
      [--interface uagv] [--manufacturer Autopilot] [--robots SERIAL,SERIAL,...]
      [--site DIR] [--autopilot BINARY] [--requests FILE] [--request "FROM -> TO"]...
      [--timeout S] [--table-every S] [--allowed-deviation M]
      [--summary FILE.json] [--capture FILE.jsonl]

Example (the test broker of tests/fleet/mosquitto_conf.sh):
  tools/fleet_dispatcher.py --host 127.0.0.1 --port 8883 --cafile pki/ca.crt \\
      --certfile pki/dispatcher.crt --keyfile pki/dispatcher.key \\
      --username dispatcher --password-file pki/dispatcher.password \\
      --request "Main Building -> Hale Library" --summary summary.json

Broker: TLS when --cafile or --certfile is given (port 8883 by default, else 1883), the broker's
name checked against its certificate. --password-file holds the password on its first line.

Topics: <interface>/v2/<manufacturer>/<serialNumber>/<topic>. The dispatcher subscribes to the
robots' state and connection (QoS 1) and publishes order (QoS 1, not retained). The robots are
the --robots serials, else every serial seen on those topics.

A delivery is one order of three released nodes and two released edges, no actions:
  sequenceId 0  where the robot is: its lastNodeId, or, when that is empty (or the dispatcher's
                own "<serial>-here" of an earlier order), a node "<serial>-here" with a
                nodePosition at the robot's agvPosition (x, y, mapId; allowedDeviationXY
                --allowed-deviation, default 2 m)
  sequenceId 2  FROM, sequenceId 4  TO (place names on the site's map, as `autopilot places`
                prints them), edges 1 and 3 between them;
orderId "<serial>-<request number>-<8 hex>", orderUpdateId 0, headerId counted per topic.

Assignment, FIFO over the requests: each pending request goes to the idle robot with the
shortest route from its position to FROM. Idle: connection ONLINE, a state with no node states
and no unfinished action, no FATAL error, operatingMode AUTOMATIC or SEMIAUTOMATIC, position
initialised, and no order of this dispatcher outstanding. Requests wait until a robot is idle.
Route length: `BINARY route --from LAT,LON --to FROM --site DIR --json` (its length_m), the
robot's position taken from its state's GEO_POSITION information ("lat,lon"), else from its
agvPosition through the site's [origin]. When BINARY is not there (or not executable) the
straight-line distance to the place (its point read from the site's OSM map) stands in, and the
output says so; a place not found that way ranks every robot last (the robot judges the name).
A place the route tool does not know fails its request ("unknown_place") without an order; a
robot without a route to FROM is passed over for it.

Following an order: complete when the robot's state has the orderId, no node or edge states, is
not driving and its lastNodeId is TO; counted once per orderId, so a state repeated after a
reconnect never counts twice. Refused when an error (WARNING or FATAL) in its state references
the orderId and the robot is not running it (its state has another orderId, or no node states
left short of TO) or the error is FATAL: the request fails and is not given out again; a WARNING
on an order that runs is only reported. A robot that goes OFFLINE or CONNECTIONBROKEN during an
order is reported and its order still waited for (the standard has the robot finish its base).
An order whose state never shows it is sent again every 10 s (a repeat the robot ignores,
6.6.4.3).

Output: one line per event on stdout ("[  12.3s] assigned ...", completed, refused, connection
changes), and every --table-every seconds (default 5, 0 = never) a table of the robots: serial,
connection, status, order, last node, remaining nodes, driving, battery %, errors.

Exit status: 0 when every request completed exactly once; 1 otherwise (a refusal, an unknown
place, the --timeout, default 600 s, the broker refusing or unreachable); 2 bad usage.

--summary FILE.json: {"ok", "exit_code", "started", "elapsed_s", "distance", "requests": [
  {"request", "from", "to", "robot", "orderId", "assigned_s", "completed_s", "outcome",
   "route_m", "error"}]}; times in seconds since the start, null when it did not happen; outcome
one of completed, refused, unknown_place, no_route (never assigned: no robot had a route),
robot_offline, timeout, no_broker, interrupted.
--capture FILE.jsonl: every message seen on <interface>/# (the dispatcher's own orders
included), one JSON object a line: {"topic", "received" (ISO 8601 UTC), "t" (s since start),
"qos", "retain", "payload" (the text)}; tests/fleet/vda5050_validate.py checks it.

Requests file: one "FROM -> TO" a line; "#" starts a comment; blank lines are skipped. The file's
requests come first, then the --request ones, in the order given.

Needs python3-paho-mqtt 1.6 (Debian 12).
"""

import argparse
import bz2
import gzip
import json
import math
import os
import ssl
import subprocess
import sys
import threading
import time
import tomllib
import uuid
import xml.etree.ElementTree as ET
from datetime import datetime, timezone
from pathlib import Path

import paho.mqtt.client as mqtt

ROOT = Path(__file__).resolve().parent.parent
VERSION = "2.1.0"
MAJOR = "v" + VERSION.split(".")[0]
DRIVABLE_MODES = ("AUTOMATIC", "SEMIAUTOMATIC")
FINAL_ACTION_STATES = ("FINISHED", "FAILED")
RESEND_S = 10.0
ROUTE_TIMEOUT_S = 60.0
ERROR_RETRY_S = 10.0
CONNECT_TIMEOUT_S = 10.0


def iso_now():
    now = datetime.now(timezone.utc)
    return now.strftime("%Y-%m-%dT%H:%M:%S.") + f"{now.microsecond // 1000:03d}Z"


def fold(name):
    return " ".join(name.split()).casefold()


def haversine_m(lat1, lon1, lat2, lon2):
    p1, p2 = math.radians(lat1), math.radians(lat2)
    dp, dl = p2 - p1, math.radians(lon2 - lon1)
    a = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * 6371008.8 * math.asin(min(1.0, math.sqrt(a)))


def parse_request(text, where, comments):
    body = text.split("#", 1)[0] if comments else text
    body = body.strip()
    if not body:
        return None
    parts = body.split("->")
    if len(parts) != 2 or not parts[0].strip() or not parts[1].strip():
        raise ValueError(f"{where}: want 'FROM -> TO', got {text.strip()!r}")
    return parts[0].strip(), parts[1].strip()


class Site:
    """The site folder (or its site.toml): its name, ENU origin and map file."""

    def __init__(self, path):
        self.arg = str(path)
        toml = Path(path)
        if toml.is_dir():
            toml = toml / "site.toml"
        self.name = self.origin = self.map_path = self.problem = None
        try:
            data = tomllib.loads(toml.read_text(encoding="utf-8"))
            site = data.get("site", {})
            self.name = site.get("name")
            origin = data.get("origin", {})
            if "lat_deg" in origin and "lon_deg" in origin:
                self.origin = (float(origin["lat_deg"]), float(origin["lon_deg"]))
            if site.get("map_file"):
                self.map_path = toml.parent / site["map_file"]
        except (OSError, ValueError, TypeError, AttributeError) as e:
            self.problem = f"{toml}: {e}"

    def enu_to_geo(self, x, y):
        """Local ENU metres -> (lat, lon) degrees on the WGS84 ellipsoid, near the origin."""
        if self.origin is None:
            return None
        a, e2 = 6378137.0, 6.69437999014e-3
        lat0 = math.radians(self.origin[0])
        s = 1.0 - e2 * math.sin(lat0) ** 2
        meridian = a * (1.0 - e2) / s ** 1.5
        normal = a / math.sqrt(s)
        return (self.origin[0] + math.degrees(y / meridian),
                self.origin[1] + math.degrees(x / (normal * math.cos(lat0))))


class MapPlaces:
    """Named places of an OSM XML map and their delivery points, for straight-line distances:
    a node's location; a closed way's entrance (main, then yes, then another but emergency),
    else the mean of its corners; an open way's halfway point; a relation's members' mean."""

    NAME_KEYS = ("name", "name:en", "ref", "addr:housename")
    ALIAS_KEYS = ("alt_name", "official_name", "short_name", "old_name", "loc_name")

    def __init__(self, path):
        self.points = {}  # folded name -> (lat, lon), the first (ways before nodes) wins
        opener = {".gz": gzip.open, ".bz2": bz2.open}.get(Path(path).suffix, open)
        nodes, ways, relations = {}, {}, []
        with opener(path, "rb") as f:
            for _, el in ET.iterparse(f):
                tags = {t.get("k"): t.get("v") for t in el.findall("tag")}
                if el.tag == "node":
                    nodes[el.get("id")] = (float(el.get("lat")), float(el.get("lon")), tags)
                elif el.tag == "way":
                    ways[el.get("id")] = ([n.get("ref") for n in el.findall("nd")], tags)
                elif el.tag == "relation":
                    relations.append(([(m.get("type"), m.get("ref")) for m in
                                       el.findall("member")], tags))
                if el.tag in ("way", "relation"):
                    el.clear()
        named = []
        for refs, tags in ways.values():
            pts = [nodes[r] for r in refs if r in nodes]
            if pts:
                named.append((tags, self._way_anchor(refs, pts)))
        for members, tags in relations:
            pts = []
            for kind, ref in members:
                if kind == "node" and ref in nodes:
                    pts.append(nodes[ref])
                elif kind == "way" and ref in ways:
                    pts += [nodes[r] for r in ways[ref][0] if r in nodes]
            if pts:
                named.append((tags, (sum(q[0] for q in pts) / len(pts),
                                     sum(q[1] for q in pts) / len(pts))))
        for lat, lon, tags in nodes.values():
            named.append((tags, (lat, lon)))
        for tags, point in named:
            for key in self.NAME_KEYS + self.ALIAS_KEYS:
                if tags.get(key):
                    self.points.setdefault(fold(tags[key]), point)

    @staticmethod
    def _way_anchor(refs, pts):
        if len(refs) > 3 and refs[0] == refs[-1]:
            for wanted in ("main", "yes", None):
                for lat, lon, tags in pts:
                    entrance = tags.get("entrance")
                    if entrance and (entrance == wanted or
                                     (wanted is None and entrance != "emergency")):
                        return lat, lon
            corners = pts[:-1]
            return (sum(p[0] for p in corners) / len(corners),
                    sum(p[1] for p in corners) / len(corners))
        lengths = [haversine_m(a[0], a[1], b[0], b[1]) for a, b in zip(pts, pts[1:])]
        half = sum(lengths) / 2
        for (a, b), seg in zip(zip(pts, pts[1:]), lengths):
            if seg >= half and seg > 0:
                f = half / seg
                return a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])
            half -= seg
        return pts[0][0], pts[0][1]

    def find(self, name):
        return self.points.get(fold(name))


class Distances:
    """Route length from a robot's position to a place: the route tool, else straight line."""

    def __init__(self, binary, site):
        self.binary = str(binary)
        self.site = site
        self.use_binary = os.path.isfile(self.binary) and os.access(self.binary, os.X_OK)
        self.cache = {}
        self.places = None
        self.places_problem = None
        if self.use_binary:
            self.describe = f"route length by {self.binary} route"
        else:
            self.describe = (f"straight-line distance (no autopilot binary at {self.binary}; "
                             "route lengths unknown)")

    def _load_places(self):
        if self.places is not None or self.places_problem is not None:
            return
        if self.site.map_path is None:
            self.places_problem = self.site.problem or f"no map_file in {self.site.arg}"
            return
        try:
            self.places = MapPlaces(self.site.map_path)
        except (OSError, ET.ParseError, ValueError, EOFError) as e:
            self.places_problem = f"{self.site.map_path}: {e}"

    def length(self, geo, place):
        """(status, metres, detail): status ok, unknown (no figure: rank last), unknown_place,
        no_route or error (this robot is not a candidate now)."""
        if geo is None:
            return "unknown", None, "robot position has no lat,lon (no GEO_POSITION, no origin)"
        key = (round(geo[0], 5), round(geo[1], 5), place)  # ~1 m
        now = time.monotonic()
        if key in self.cache and self.cache[key][0] > now:
            return self.cache[key][1]
        result = self._query(geo, place)
        # A failed query is not tried again for a while; the others hold.
        self.cache[key] = (now + (ERROR_RETRY_S if result[0] == "error" else math.inf), result)
        return result

    def _query(self, geo, place):
        if not self.use_binary:
            self._load_places()
            if self.places is None:
                return "unknown", None, f"no place coordinates: {self.places_problem}"
            point = self.places.find(place)
            if point is None:
                return "unknown", None, f"place {place!r} not found in {self.site.map_path}"
            return "ok", haversine_m(geo[0], geo[1], point[0], point[1]), "straight line"
        cmd = [self.binary, "route", "--from", f"{geo[0]:.7f},{geo[1]:.7f}", "--to", place,
               "--site", self.site.arg, "--json"]
        try:
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=ROUTE_TIMEOUT_S)
        except (OSError, subprocess.TimeoutExpired) as e:
            return "error", None, f"route tool: {e}"
        err = " ".join(p.stderr.split())[:300]
        if p.returncode == 2 and "unknown place" in p.stderr.lower():
            return "unknown_place", None, err or f"unknown place {place!r}"
        if p.returncode == 3:
            return "no_route", None, err or "no route"
        if p.returncode != 0:
            return "error", None, f"route tool exit {p.returncode}: {err}"
        try:
            return "ok", float(json.loads(p.stdout)["length_m"]), "route"
        except (ValueError, KeyError, TypeError) as e:
            return "error", None, f"route tool output: {e}"


class Request:
    def __init__(self, number, source, target):
        self.number, self.source, self.target = number, source, target
        self.robot = self.order_id = self.order = None
        self.assigned_s = self.completed_s = self.route_m = None
        self.outcome = self.error = self.problem = self.problem_status = None
        self.sent_at = None
        self.seen = False  # a state of the robot has shown the orderId
        self.warnings = set()

    def __str__(self):
        return f"request {self.number} ({self.source} -> {self.target})"

    def summary(self):
        return {"request": self.number, "from": self.source, "to": self.target,
                "robot": self.robot, "orderId": self.order_id,
                "assigned_s": self.assigned_s, "completed_s": self.completed_s,
                "outcome": self.outcome, "route_m": self.route_m, "error": self.error}


class Robot:
    def __init__(self, serial):
        self.serial = serial
        self.connection = None
        self.state = None
        self.request = None  # the outstanding request of this dispatcher

    def why_not_idle(self):
        s = self.state
        if self.connection != "ONLINE":
            return (self.connection or "no connection").lower()
        if s is None:
            return "no state"
        if self.request is not None:
            return "order"
        if s.get("nodeStates") or s.get("edgeStates"):
            return "busy"
        if any(isinstance(a, dict) and a.get("actionStatus") not in FINAL_ACTION_STATES
               for a in s.get("actionStates") or []):
            return "actions"
        if any(isinstance(e, dict) and e.get("errorLevel") == "FATAL"
               for e in s.get("errors") or []):
            return "fatal"
        if s.get("operatingMode") not in DRIVABLE_MODES:
            return str(s.get("operatingMode") or "no mode").lower()
        pos = s.get("agvPosition")
        if not isinstance(pos, dict) or pos.get("positionInitialized") is not True or not all(
                isinstance(pos.get(k), (int, float)) for k in ("x", "y")):
            return "no position"
        return None

    def geo(self, site):
        s = self.state or {}
        for info in s.get("information") or []:
            if isinstance(info, dict) and info.get("infoType") == "GEO_POSITION":
                try:
                    lat, lon = (float(v) for v in str(info.get("infoDescription")).split(","))
                    return lat, lon
                except ValueError:
                    pass
        pos = s.get("agvPosition")
        if isinstance(pos, dict) and isinstance(pos.get("x"), (int, float)) and \
                isinstance(pos.get("y"), (int, float)):
            return site.enu_to_geo(pos["x"], pos["y"])
        return None


class Dispatcher:
    def __init__(self, args, requests):
        self.args = args
        self.requests = requests
        self.allowed = set(args.robots) if args.robots else None
        self.robots = {s: Robot(s) for s in sorted(self.allowed or ())}
        self.site = Site(args.site)
        self.distances = Distances(args.autopilot, self.site)
        self.lock = threading.RLock()
        self.t0 = time.monotonic()
        self.started = iso_now()
        self.header_ids = {}
        self.completed_orders = set()
        self.connack = threading.Event()
        self.connack_rc = None
        self.connected = False
        self.network = None
        self.network_error = None
        self.stopping = threading.Event()
        self.capture = open(args.capture, "w", encoding="utf-8") if args.capture else None
        self.prefix = f"{args.interface}/{MAJOR}/{args.manufacturer}/"

    # --- output -------------------------------------------------------------------------------
    def elapsed(self):
        return round(time.monotonic() - self.t0, 3)

    def event(self, text):
        with self.lock:
            print(f"[{self.elapsed():7.1f}s] {text}", flush=True)

    def table(self):
        rows = [("serial", "connection", "status", "order", "last node", "remaining", "driving",
                 "battery", "errors")]
        with self.lock:
            for serial in sorted(self.robots):
                r = self.robots[serial]
                s = r.state or {}
                nodes = [str(n.get("nodeId")) for n in s.get("nodeStates") or []
                         if isinstance(n, dict)]
                remaining = f"{len(nodes)}" + (f": {' > '.join(nodes)}" if nodes else "")
                battery = (s.get("batteryState") or {}).get("batteryCharge")
                errors = [f"{e.get('errorType')}({str(e.get('errorLevel', '?'))[:1]})"
                          for e in s.get("errors") or [] if isinstance(e, dict)]
                driving = s.get("driving")
                rows.append((serial, r.connection or "-", r.why_not_idle() or "idle",
                             s.get("orderId") or "-", s.get("lastNodeId") or "-",
                             remaining if r.state else "-",
                             "-" if driving is None else ("yes" if driving else "no"),
                             "-" if not isinstance(battery, (int, float)) else f"{battery:.0f}%",
                             ", ".join(errors) or "-"))
            if len(rows) == 1:
                rows.append(("(no robot seen yet)",) + ("",) * 8)
            widths = [max(len(str(row[i])[:40]) for row in rows) for i in range(len(rows[0]))]
            print(f"[{self.elapsed():7.1f}s] robots:", flush=False)
            for row in rows:
                print("  " + "  ".join(str(c)[:40].ljust(w) for c, w in zip(row, widths)).rstrip())
            sys.stdout.flush()

    # --- MQTT ---------------------------------------------------------------------------------
    def _on_connect(self, client, userdata, flags, rc):
        self.connack_rc = rc
        if rc == 0:
            if self.capture:
                subs = [(f"{self.args.interface}/#", 1)]
            else:
                subs = [(self.prefix + "+/state", 1), (self.prefix + "+/connection", 1)]
            client.subscribe(subs)
            if self.connected:
                self.event("broker connection back")
            self.connected = True
        self.connack.set()

    def _on_disconnect(self, client, userdata, rc):
        if rc != 0 and self.connected:
            self.event(f"broker connection lost ({mqtt.error_string(rc)}); reconnecting")

    def _on_message(self, client, userdata, msg):
        text = msg.payload.decode("utf-8", errors="replace")
        with self.lock:
            if self.capture:
                self.capture.write(json.dumps({
                    "topic": msg.topic, "received": iso_now(), "t": self.elapsed(),
                    "qos": msg.qos, "retain": bool(msg.retain), "payload": text}) + "\n")
                self.capture.flush()
            if not msg.topic.startswith(self.prefix):
                return
            levels = msg.topic[len(self.prefix):].split("/")
            if len(levels) != 2 or levels[1] not in ("state", "connection") or not text:
                return
            serial, topic = levels
            if self.allowed is not None and serial not in self.allowed:
                return
            try:
                message = json.loads(text)
            except ValueError:
                self.event(f"{serial}: {topic} message is not JSON; ignored")
                return
            if not isinstance(message, dict):
                return
            robot = self.robots.get(serial)
            if robot is None:
                robot = self.robots[serial] = Robot(serial)
                self.event(f"{serial}: robot seen (on {topic})")
            if topic == "connection":
                self._on_connection(robot, message.get("connectionState"))
            else:
                robot.state = message
                if robot.request is not None:
                    self._judge(robot, robot.request, message)

    def _on_connection(self, robot, connection):
        previous, robot.connection = robot.connection, connection
        if previous == connection:
            return
        req = robot.request
        if req is not None and connection != "ONLINE":
            self.event(f"{robot.serial}: {connection} during order {req.order_id} ({req}); "
                       "waiting for it")
        elif req is not None:
            self.event(f"{robot.serial}: ONLINE again during order {req.order_id}")
        else:
            self.event(f"{robot.serial}: connection {previous or '-'} -> {connection}")

    def _judge(self, robot, req, s):
        """A state of the robot that runs req: completion, refusal, warnings."""
        oid = req.order_id
        holds = s.get("orderId") == oid
        req.seen = req.seen or holds
        mine = []
        for e in s.get("errors") or []:
            if isinstance(e, dict) and e.get("errorLevel") in ("WARNING", "FATAL") and any(
                    isinstance(ref, dict) and ref.get("referenceKey") == "orderId" and
                    ref.get("referenceValue") == oid for ref in e.get("errorReferences") or []):
                mine.append(e)
        done = (holds and not s.get("nodeStates") and not s.get("edgeStates") and
                s.get("driving") is False and s.get("lastNodeId") == req.target)
        if mine and not done and (not holds or not s.get("nodeStates") or
                                  any(e.get("errorLevel") == "FATAL" for e in mine)):
            e = mine[0]
            why = f"{e.get('errorType')} ({e.get('errorLevel')})"
            if e.get("errorDescription"):
                why += f": {e['errorDescription']}"
            self._finish(req, "refused", why)
            self.event(f"refused: {req}, order {oid} by {robot.serial}: {why}")
            return
        for e in mine:
            key = (e.get("errorType"), e.get("errorDescription"))
            if key not in req.warnings:
                req.warnings.add(key)
                self.event(f"{robot.serial}: warning on order {oid}: {e.get('errorType')}: "
                           f"{e.get('errorDescription', '')}")
        if done and oid not in self.completed_orders:
            self.completed_orders.add(oid)
            req.completed_s = self.elapsed()
            self._finish(req, "completed", None)
            self.event(f"completed: {req}, order {oid} by {robot.serial} in "
                       f"{req.completed_s - req.assigned_s:.1f} s")

    def _finish(self, req, outcome, error):
        req.outcome, req.error = outcome, error
        robot = self.robots.get(req.robot)
        if robot is not None and robot.request is req:
            robot.request = None

    # --- orders -------------------------------------------------------------------------------
    def _publish(self, serial, topic, body):
        full = self.prefix + f"{serial}/{topic}"
        header_id = self.header_ids.get(full, -1) + 1
        self.header_ids[full] = header_id
        message = {"headerId": header_id, "timestamp": iso_now(), "version": VERSION,
                   "manufacturer": self.args.manufacturer, "serialNumber": serial}
        message.update(body)
        self.client.publish(full, json.dumps(message), qos=1, retain=False)
        return message

    def _order_body(self, robot, req, order_id):
        s = robot.state
        here = f"{robot.serial}-here"
        first = {"nodeId": s.get("lastNodeId") or here, "sequenceId": 0, "released": True,
                 "actions": []}
        if first["nodeId"] == here:
            pos = s["agvPosition"]
            first["nodePosition"] = {"x": pos["x"], "y": pos["y"],
                                     "mapId": pos.get("mapId") or self.site.name or "",
                                     "allowedDeviationXY": self.args.allowed_deviation}
        nodes = [first,
                 {"nodeId": req.source, "sequenceId": 2, "released": True, "actions": []},
                 {"nodeId": req.target, "sequenceId": 4, "released": True, "actions": []}]
        edges = [{"edgeId": f"{order_id}-e{a['sequenceId'] + 1}",
                  "sequenceId": a["sequenceId"] + 1, "released": True,
                  "startNodeId": a["nodeId"], "endNodeId": b["nodeId"], "actions": []}
                 for a, b in zip(nodes, nodes[1:])]
        return {"orderId": order_id, "orderUpdateId": 0, "nodes": nodes, "edges": edges}

    def _assign(self, req, serial, length):
        with self.lock:
            robot = self.robots[serial]
            if req.outcome is not None or robot.why_not_idle() is not None:
                return False
            order_id = f"{serial}-{req.number}-{uuid.uuid4().hex[:8]}"
            req.order = self._order_body(robot, req, order_id)
            req.robot, req.order_id, req.route_m = serial, order_id, \
                None if length is None else round(length, 1)
            req.assigned_s = self.elapsed()
            robot.request = req
            self._publish(serial, "order", req.order)
            req.sent_at = time.monotonic()
            how = "distance unknown" if length is None else f"{length:.0f} m to {req.source}"
            self.event(f"assigned: {req} to {serial}, order {order_id} ({how})")
            return True

    def _dispatch(self):
        with self.lock:
            pending = [r for r in self.requests if r.outcome is None and r.robot is None]
            idle = {s: r.geo(self.site) for s, r in self.robots.items()
                    if r.why_not_idle() is None}
        for req in pending:
            if not idle:
                return
            best = None
            for serial in sorted(idle):
                status, length, detail = self.distances.length(idle[serial], req.source)
                if status == "unknown_place":
                    with self.lock:
                        self._finish(req, "unknown_place", detail)
                    self.event(f"failed: {req}: {detail}")
                    best = None
                    break
                if status in ("no_route", "error"):
                    if req.problem != detail:
                        self.event(f"{serial} cannot take {req} now: {detail}")
                    req.problem, req.problem_status = detail, status
                    continue
                rank = (math.inf if length is None else length, serial)
                if best is None or rank < best[0]:
                    best = (rank, serial, length)
            if best is not None and self._assign(req, best[1], best[2]):
                del idle[best[1]]

    def _resend(self):
        now = time.monotonic()
        with self.lock:
            for req in self.requests:
                robot = self.robots.get(req.robot) if req.robot else None
                if (req.outcome is None and robot is not None and not req.seen and
                        robot.connection == "ONLINE" and now - req.sent_at >= RESEND_S):
                    self._publish(robot.serial, "order", req.order)
                    req.sent_at = now
                    self.event(f"{robot.serial}: no state with order {req.order_id} yet; "
                               "sent again")

    # --- run ----------------------------------------------------------------------------------
    def connect(self):
        a = self.args
        self.client = mqtt.Client(client_id=a.client_id, clean_session=True,
                                  protocol=mqtt.MQTTv311)
        if a.cafile or a.certfile:
            self.client.tls_set(ca_certs=a.cafile, certfile=a.certfile, keyfile=a.keyfile)
        if a.username:
            password = None
            if a.password_file:
                with open(a.password_file, encoding="utf-8") as f:
                    password = f.readline().rstrip("\r\n")
            self.client.username_pw_set(a.username, password)
        self.client.on_connect = self._on_connect
        self.client.on_disconnect = self._on_disconnect
        self.client.on_message = self._on_message
        self.client.reconnect_delay_set(1, 10)
        try:
            self.client.connect(a.host, a.port, keepalive=15)
        except (OSError, ValueError) as e:  # ssl errors are OSErrors
            hint = ""
            if isinstance(e, ssl.SSLError) and not isinstance(e, ssl.SSLCertVerificationError):
                hint = " (did the broker refuse the client certificate?)"
            return f"cannot connect to {a.host}:{a.port}: {e}{hint}"
        self.network = threading.Thread(target=self._network, name="mqtt", daemon=True)
        self.network.start()
        if not self.connack.wait(CONNECT_TIMEOUT_S):
            return f"no answer from the broker at {a.host}:{a.port} in {CONNECT_TIMEOUT_S:.0f} s"
        if self.network_error:
            return (f"connection to {a.host}:{a.port} lost before the broker answered: "
                    f"{self.network_error} (client certificate refused?)")
        if self.connack_rc != 0:
            return f"broker refused the connection: {mqtt.connack_string(self.connack_rc)}"
        return None

    def _network(self):
        """paho's loop, kept alive across TLS errors it does not handle itself (a TLS 1.3
        alert after the handshake surfaces as an exception out of its loop)."""
        first = True
        while not self.stopping.is_set():
            try:
                if not first:
                    self.client.reconnect()
                first = False
                self.client.loop_forever()
                return
            except (OSError, ValueError) as e:
                if not self.connack.is_set():
                    self.network_error = str(e)
                    self.connack.set()
                    return
                self.event(f"broker connection error: {e}; reconnecting")
                self.stopping.wait(2.0)

    def disconnect(self):
        self.stopping.set()
        try:
            self.client.disconnect()
        except (OSError, ValueError):
            pass  # the connection is gone already
        if self.network is not None:
            self.network.join(5.0)

    def run(self):
        self.event(f"dispatcher: {len(self.requests)} request(s); distance: "
                   f"{self.distances.describe}")
        if self.site.problem:
            self.event(f"site: {self.site.problem}")
        problem = self.connect()
        if problem:
            self.event(problem)
            if self.network is not None:
                self.disconnect()
            for req in self.requests:
                req.outcome, req.error = "no_broker", problem
            return self.finish(1)
        self.event(f"connected to {self.args.host}:{self.args.port} as {self.args.client_id}")
        deadline = self.t0 + self.args.timeout
        next_table = self.t0 + self.args.table_every if self.args.table_every > 0 else math.inf
        interrupted = False
        try:
            while True:
                with self.lock:
                    if all(r.outcome is not None for r in self.requests):
                        break
                now = time.monotonic()
                if now >= deadline:
                    self.event(f"timeout after {self.args.timeout:g} s")
                    break
                self._dispatch()
                self._resend()
                if now >= next_table:
                    self.table()
                    while next_table <= now:
                        next_table += self.args.table_every
                time.sleep(0.2)
        except KeyboardInterrupt:
            interrupted = True
            self.event("interrupted")
        with self.lock:
            for req in self.requests:
                if req.outcome is not None:
                    continue
                robot = self.robots.get(req.robot) if req.robot else None
                if interrupted:
                    req.outcome = "interrupted"
                elif robot is not None and robot.connection != "ONLINE":
                    req.outcome, req.error = "robot_offline", \
                        f"{robot.serial} {robot.connection} with order {req.order_id} open"
                elif robot is not None:
                    req.outcome, req.error = "timeout", f"order {req.order_id} not completed"
                else:
                    req.outcome = "no_route" if req.problem_status == "no_route" else "timeout"
                    req.error = f"not assigned: {req.problem or 'no idle robot'}"
        if self.args.table_every > 0:
            self.table()
        self.disconnect()
        ok = all(r.outcome == "completed" for r in self.requests)
        return self.finish(0 if ok else 1)

    def finish(self, code):
        done = sum(r.outcome == "completed" for r in self.requests)
        for req in self.requests:
            extra = f": {req.error}" if req.error else ""
            self.event(f"result: {req}: {req.outcome}" + (f" by {req.robot}" if req.robot else "")
                       + extra)
        self.event(f"{done} of {len(self.requests)} deliveries completed")
        if self.args.summary:
            summary = {"ok": code == 0, "exit_code": code, "started": self.started,
                       "elapsed_s": self.elapsed(), "distance": self.distances.describe,
                       "requests": [r.summary() for r in self.requests]}
            Path(self.args.summary).write_text(json.dumps(summary, indent=2) + "\n",
                                               encoding="utf-8")
        if self.capture:
            with self.lock:
                self.capture.close()
                self.capture = None
        return code


def main(argv=None):
    p = argparse.ArgumentParser(
        description="Reference VDA 5050 2.1 dispatcher: deliveries FROM -> TO as orders to the "
                    "closest idle robot, followed to completion.")
    p.add_argument("--host", default="127.0.0.1", help="MQTT broker (default 127.0.0.1)")
    p.add_argument("--port", type=int, help="broker port (default 8883 with TLS, else 1883)")
    p.add_argument("--cafile", help="CA certificate(s) to trust for the broker (enables TLS)")
    p.add_argument("--certfile", help="client certificate (enables TLS)")
    p.add_argument("--keyfile", help="client certificate's key")
    p.add_argument("--username", help="MQTT user name")
    p.add_argument("--password-file", help="file whose first line is the MQTT password")
    p.add_argument("--client-id", default=f"fleet-dispatcher-{os.getpid()}",
                   help="MQTT client id (default fleet-dispatcher-PID)")
    p.add_argument("--interface", default="uagv", help="first topic level (default uagv)")
    p.add_argument("--manufacturer", default="Autopilot", help="default Autopilot")
    p.add_argument("--robots", type=lambda s: [x.strip() for x in s.split(",") if x.strip()],
                   help="serial numbers, comma-separated (default: every robot seen)")
    p.add_argument("--site", default=str(ROOT / "maps" / "campus"),
                   help="site folder or its site.toml (default: the bundled campus)")
    p.add_argument("--autopilot", default=str(ROOT / "build" / "default" / "src" / "app" /
                                             "autopilot"),
                   help="autopilot binary for route lengths (default build/default/src/app/"
                        "autopilot); absent: straight-line distances")
    p.add_argument("--requests", help="file of 'FROM -> TO' lines (# comments)")
    p.add_argument("--request", action="append", default=[], metavar="'FROM -> TO'",
                   help="one delivery; repeatable")
    p.add_argument("--timeout", type=float, default=600.0,
                   help="give up after this many seconds (default 600)")
    p.add_argument("--table-every", type=float, default=5.0,
                   help="print the robot table every S seconds (default 5; 0 = never)")
    p.add_argument("--allowed-deviation", type=float, default=2.0, metavar="M",
                   help="allowedDeviationXY of a '<serial>-here' start node (default 2 m)")
    p.add_argument("--summary", help="write the outcome per request to this JSON file")
    p.add_argument("--capture", help="record every message on <interface>/# to this JSON lines "
                                     "file")
    args = p.parse_args(argv)
    if args.port is None:
        args.port = 8883 if (args.cafile or args.certfile) else 1883
    if args.password_file and not args.username:
        p.error("--password-file needs --username")
    if args.keyfile and not args.certfile:
        p.error("--keyfile needs --certfile")
    if args.timeout <= 0 or args.table_every < 0 or args.allowed_deviation < 0:
        p.error("--timeout must be > 0, --table-every and --allowed-deviation >= 0")
    for name in ("interface", "manufacturer"):
        value = getattr(args, name)
        if not value or any(c in value for c in "/#+$"):
            p.error(f"--{name} {value!r}: not a topic level")

    requests = []
    try:
        if args.requests:
            with open(args.requests, encoding="utf-8") as f:
                for n, line in enumerate(f, 1):
                    pair = parse_request(line, f"{args.requests}:{n}", comments=True)
                    if pair:
                        requests.append(pair)
        for text in args.request:
            pair = parse_request(text, "--request", comments=False)
            if pair:
                requests.append(pair)
    except (OSError, ValueError) as e:
        p.error(str(e))
    if not requests:
        p.error("no requests: give --requests FILE and/or --request 'FROM -> TO'")
    reqs = [Request(i, a, b) for i, (a, b) in enumerate(requests, 1)]
    return Dispatcher(args, reqs).run()


if __name__ == "__main__":
    sys.exit(main())
