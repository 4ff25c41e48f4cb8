#!/usr/bin/env python3
"""A whole simulated craniotomy from the REST API, with the standard library only:
plan a window on a model -> register a depth-camera cloud -> create and start a session ->
watch it live over the WebSocket -> print the surgical truth.

  CRANIO_URL=http://127.0.0.1:8080 CRANIO_TOKEN=... \\
    examples/rest/craniotomy.py --cloud view.pcd --camera view.json [--model-id 1]

view.pcd / view.json come from `build/tools/cranio-camera --out view.pcd > view.json` (the
simulated camera: the cloud, T_base_camera from hand-eye calibration, and a rough initial
pose as a cell layout would give). With a real camera, pass your cloud and your own
T_base_camera / initial pose in the same JSON shape. Exit code 0 only if the session ends
"done" with the flap free and no dural injury.
"""
import argparse
import base64
import json
import os
import socket
import struct
import sys
import urllib.error
import urllib.parse
import urllib.request

URL = os.environ.get("CRANIO_URL", "http://127.0.0.1:8080")
TOKEN = os.environ.get("CRANIO_TOKEN", "")
_DEMO_TOKEN = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", ".cranio-demo",
                           "admin-token")
if not TOKEN and os.path.exists(_DEMO_TOKEN):
    TOKEN = open(_DEMO_TOKEN).read().strip()


def api(method, path, body=None, raw=None, content_type="application/json"):
    data = raw if raw is not None else (json.dumps(body).encode() if body is not None else None)
    req = urllib.request.Request(URL + path, data=data, method=method)
    req.add_header("Authorization", "Bearer " + TOKEN)
    if data is not None:
        req.add_header("Content-Type", content_type)
    try:
        with urllib.request.urlopen(req, timeout=300) as r:
            return json.loads(r.read() or b"null")
    except urllib.error.HTTPError as e:
        err = json.loads(e.read() or b"{}").get("error", {})
        sys.exit(f"{method} {path}: HTTP {e.code} {err.get('code')}: {err.get('message')}")


class WebSocket:
    """The client half of RFC 6455, enough for text frames from craniod."""

    def __init__(self, path):
        u = urllib.parse.urlparse(URL)
        self.sock = socket.create_connection((u.hostname, u.port or 80), timeout=120)
        key = base64.b64encode(os.urandom(16)).decode()
        sep = "&" if "?" in path else "?"
        self.sock.sendall(
            (f"GET {path}{sep}access_token={TOKEN} HTTP/1.1\r\nHost: {u.hostname}\r\n"
             f"Upgrade: websocket\r\nConnection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
             "Sec-WebSocket-Version: 13\r\n\r\n").encode())
        head = b""
        while b"\r\n\r\n" not in head:
            chunk = self.sock.recv(4096)
            if not chunk:
                sys.exit("live: the server closed the upgrade")
            head += chunk
        status, self.buf = head.split(b"\r\n\r\n", 1)
        if b" 101 " not in status.split(b"\r\n")[0]:
            sys.exit("live: upgrade refused: " + status.split(b"\r\n")[0].decode())

    def _read(self, n):
        while len(self.buf) < n:
            chunk = self.sock.recv(65536)
            if not chunk:
                raise EOFError
            self.buf += chunk
        out, self.buf = self.buf[:n], self.buf[n:]
        return out

    def messages(self):
        """Yields decoded JSON messages until the server closes."""
        message = b""
        while True:
            try:
                b0, b1 = self._read(2)
            except EOFError:
                return
            n = b1 & 0x7F
            if n == 126:
                n = struct.unpack(">H", self._read(2))[0]
            elif n == 127:
                n = struct.unpack(">Q", self._read(8))[0]
            payload = self._read(n)
            opcode = b0 & 0x0F
            if opcode == 8:  # close
                return
            if opcode in (0, 1):
                message += payload
                if b0 & 0x80:
                    yield json.loads(message)
                    message = b""


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--cloud", required=True, help="depth-camera cloud (PCD or PLY)")
    ap.add_argument("--camera", required=True, help="JSON with T_base_camera, initial_T_camera_model, unit")
    ap.add_argument("--model-id", type=int, default=1, help="the model (1: the seeded phantom)")
    ap.add_argument("--radius", type=float, default=4.0, help="window radius, mm")
    ap.add_argument("--pitch", type=float, default=0.5, help="depth per turn, mm")
    ap.add_argument("--speed", type=float, default=20.0, help="simulation speed (1 = real time)")
    ap.add_argument("--rate", type=float, default=10.0, help="live frames per second")
    args = ap.parse_args()
    camera = json.load(open(args.camera))

    model = api("GET", f"/api/v1/models/{args.model_id}")
    top = model["stats"]["bbox_max_mm"][2]
    print(f"model {model['id']}: {model['name']}, {model['stats']['triangles']} triangles")
    plan = api("POST", "/api/v1/plans", {"model_id": args.model_id, "center_mm": [0, 0, top],
                                          "use_outer_normal": True, "radius_mm": args.radius,
                                          "depth_per_turn_mm": args.pitch})
    print(f"plan {plan['id']}: {plan['summary']['n_turns']} turns, "
          f"{plan['summary']['expected_time_s']:.0f} s expected")

    blob = api("POST", "/api/v1/blobs", raw=open(args.cloud, "rb").read(),
               content_type="application/octet-stream")
    reg = api("POST", "/api/v1/registrations", {
        "model_id": args.model_id, "cloud_hash": blob["hash"], "unit": camera.get("unit", "m"),
        "T_base_camera": camera["T_base_camera"],
        "initial_T_camera_model": camera["initial_T_camera_model"], "plan_id": plan["id"]})
    print(f"registration {reg['id']}: fitness {reg['fitness']:.3f}, RMSE {reg['rmse_mm']:.2f} mm, "
          f"estimated TRE at the window {reg['tre_mm']:.2f} mm, {reg['time_ms']['total']:.0f} ms")

    session = api("POST", "/api/v1/sessions", {"plan_id": plan["id"], "registration_id": reg["id"],
                                               "speed": args.speed})
    sid = session["id"]
    print(f"session {sid}: {session['state']}")
    live = WebSocket(f"/api/v1/sessions/{sid}/live?rate_hz={args.rate}")
    api("POST", f"/api/v1/sessions/{sid}/start")
    end = None
    for m in live.messages():
        if m["type"] == "event" and m["event"]["type"] != "layer":
            e = m["event"]
            print(f"  t={e['time_s']:7.2f} s  {e['type']:22} {json.dumps(e['details'])[:90]}")
        elif m["type"] == "frame" and m["cycle"] % 1000 < 100 / args.rate:
            print(f"  t={m['time_s']:7.2f} s  xi {m['xi']:.2f}  feed {m['feed_mm_s']:.1f} mm/s  "
                  f"|F| {m['force_n']:.1f} N  {m['state']}")
        elif m["type"] == "end":
            end = m["session"]
    if end is None:
        end = api("GET", f"/api/v1/sessions/{sid}")
    truth = end.get("truth") or {}
    print(f"session {sid}: {end['state']} {end['reason']}")
    print(f"  flap free {truth.get('flap_free')}, dural injury {truth.get('dural_injury')}, "
          f"residual {truth.get('residual_mean_mm', float('nan')):.2f} mm, "
          f"overshoot {truth.get('overshoot_mm', float('nan')):.2f} mm")
    print(f"  recording: {URL}/api/v1/sessions/{sid}/recording")
    ok = end["state"] == "done" and truth.get("flap_free") and not truth.get("dural_injury")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
