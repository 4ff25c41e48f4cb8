#!/usr/bin/env python3
"""Control-loop jitter of a real-time session in a real craniod, without and with load:
N WebSocket clients at 100 Hz on the session's live feed plus a REST client polling
GET /api/v1/sessions/{id} as fast as it can. Prints the loop's own lateness statistics (p99,
max) for both runs; the baseline is the same session with nobody watching.

  bench/session_jitter.py build/server/craniod build/plugins [--clients 20] [--seconds 20]
"""
import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent.parent / "examples" / "rest"))
import craniotomy as rest  # noqa: E402  (its api() and WebSocket client)


def run(seconds, clients):
    plan = rest.api("POST", "/api/v1/plans", {"model_id": 1, "center_mm": [0, 0, 71.3],
                                              "use_outer_normal": True, "radius_mm": 6,
                                              "depth_per_turn_mm": 0.5})
    s = rest.api("POST", "/api/v1/sessions", {"plan_id": plan["id"]})
    sid = s["id"]
    stop = threading.Event()
    counts = [0] * clients
    requests = [0]

    def watch(i):
        ws = rest.WebSocket(f"/api/v1/sessions/{sid}/live?rate_hz=100")
        for m in ws.messages():
            if m["type"] == "frame":
                counts[i] += 1
            if stop.is_set() or m["type"] == "end":
                return

    def poll():
        while not stop.is_set():
            rest.api("GET", f"/api/v1/sessions/{sid}")
            requests[0] += 1

    threads = [threading.Thread(target=watch, args=(i,), daemon=True) for i in range(clients)]
    if clients:
        threads.append(threading.Thread(target=poll, daemon=True))
    for t in threads:
        t.start()
    rest.api("POST", f"/api/v1/sessions/{sid}/start")
    time.sleep(seconds)
    stop.set()
    rest.api("POST", f"/api/v1/sessions/{sid}/abort")
    for _ in range(200):
        s = rest.api("GET", f"/api/v1/sessions/{sid}")
        if s["state"] == "aborted":
            break
        time.sleep(0.05)
    st = s["stats"]
    return {"clients": clients, "cycles": st["cycles"], "lateness_p99_ms": st["lateness_p99_ms"],
            "lateness_max_ms": st["lateness_max_ms"], "dropped_frames": st["dropped_frames"],
            "frames_per_client_per_s": (sum(counts) / max(1, clients)) / seconds,
            "rest_requests_per_s": requests[0] / seconds}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("craniod")
    ap.add_argument("plugins")
    ap.add_argument("--clients", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=20)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as work:
        ready = os.path.join(work, "ready")
        token = os.path.join(work, "token")
        proc = subprocess.Popen([args.craniod, "--port", "0", "--data-dir", os.path.join(work, "data"),
                                 "--plugin-dir", args.plugins, "--seed-phantom", "--ready-file", ready,
                                 "--initial-token-file", token, "--threads", "2"],
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            for _ in range(200):
                if os.path.exists(ready) and open(ready).read().strip():
                    break
                time.sleep(0.05)
            rest.URL = "http://127.0.0.1:" + open(ready).read().strip()
            rest.TOKEN = open(token).read().strip()
            results = [run(args.seconds, 0), run(args.seconds, args.clients)]
        finally:
            proc.terminate()
            proc.wait()
    print("| load | cycles | lateness p99 ms | lateness max ms | frames/client/s | REST req/s |")
    print("|---|---|---|---|---|---|")
    for r in results:
        load = "none (baseline)" if r["clients"] == 0 else f"{r['clients']} WS clients at 100 Hz + REST polling"
        print(f"| {load} | {r['cycles']} | {r['lateness_p99_ms']:.2f} | {r['lateness_max_ms']:.2f} | "
              f"{r['frames_per_client_per_s']:.0f} | {r['rest_requests_per_s']:.0f} |")
    print(json.dumps(results))


if __name__ == "__main__":
    main()
