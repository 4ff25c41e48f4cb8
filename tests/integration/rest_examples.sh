#!/usr/bin/env bash
# Runs the examples/rest scripts against a real craniod, as a hospital IT team would.
set -euo pipefail
craniod=$1 examples=$2 plugins=$3 camera=$4
work=$(mktemp -d)
cleanup() { [ -n "${pid:-}" ] && kill "$pid" 2>/dev/null; wait 2>/dev/null; rm -rf "$work"; }
trap cleanup EXIT
"$craniod" --port 0 --igtl-port 0 --data-dir "$work/data" --ready-file "$work/ready" \
  --initial-token-file "$work/token" --plugin-dir "$plugins" --seed-phantom \
  >"$work/out" 2>"$work/log" &
pid=$!
for _ in $(seq 1 200); do [ -f "$work/ready" ] && break; sleep 0.05; done
[ -f "$work/ready" ] || { cat "$work/log"; exit 1; }
export CRANIO_URL="http://127.0.0.1:$(cat "$work/ready")" CRANIO_TOKEN=$(cat "$work/token")

"$examples/system.sh" | grep >/dev/null '"name":"craniod"'
"$examples/create-token.sh" ward-display viewer | grep >/dev/null '"role":"viewer"'
"$examples/plugins.sh" | grep >/dev/null '"loaded"'
echo "bone" >"$work/file.bin"
"$examples/upload-blob.sh" "$work/file.bin" | grep >/dev/null '"size_bytes":5'
"$examples/audit.sh" 5 | grep >/dev/null '"action":"blob.create"'
# A bad request fails the script and shows the error envelope.
if out=$("$examples/create-token.sh" someone superuser 2>&1); then
  echo "create-token.sh accepted a bad role: $out"; exit 1
fi
grep -q '"code":"validation_failed"' <<<"$out"
# The whole craniotomy: plan, register the simulated camera's cloud, run, watch, truth.
"$camera" --out "$work/view.pcd" >"$work/view.json"
"$examples/craniotomy.py" --cloud "$work/view.pcd" --camera "$work/view.json" --speed 50 \
  >"$work/craniotomy.out" || { cat "$work/craniotomy.out"; exit 1; }
grep -q "flap free True, dural injury False" "$work/craniotomy.out"
grep -q "breakthrough_detected" "$work/craniotomy.out"
echo "rest examples: all passed"
