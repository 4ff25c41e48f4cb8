#!/usr/bin/env bash
# `cmake --install` lays out a craniod that works on its own: installed into a temporary
# prefix it checks its configuration, starts with nothing but a data folder, finds its plugins,
# their shipped models, its UI and the robot description next to it, and runs a simulated
# craniotomy with the cma perception to its end.
#   install_test.sh BUILD_DIR
set -euo pipefail
build=$1
work=$(mktemp -d)
pid=
cleanup() {
  [ -n "$pid" ] && kill "$pid" 2>/dev/null || true
  wait 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
fail() { echo "install test: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$work/prefix" >"$work/install.log" || { cat "$work/install.log"; fail "cmake --install failed"; }
p=$work/prefix
for f in bin/craniod lib/cranio/plugins/hardware_sim.so lib/cranio/plugins/perception_cma.so \
  lib/cranio/plugins/hardware_fri.so share/cranio/models/cma-craniotomy.cpm \
  share/cranio/cell/iiwa14.urdf share/cranio/systemd/craniod.service share/cranio/systemd/craniod.json; do
  [ -f "$p/$f" ] || fail "not installed: $f"
done
# The FRI plugin's own library resolves from the prefix (its RPATH), not from the build tree.
# (ldd's output is read whole first: `grep -q` closing the pipe early fails it under pipefail.)
linked=$(ldd "$p/lib/cranio/plugins/hardware_fri.so")
grep -q "$p/.*libcranio_fri" <<<"$linked" || fail "hardware_fri does not find the installed libcranio_fri: $(grep cranio <<<"$linked")"

# The unit as systemd reads it (no systemd runs here, but its parser does): with the installed
# craniod for /usr/local/bin/craniod, no unknown key, no bad value, an executable ExecStart.
if command -v systemd-analyze >/dev/null; then
  sed "s|/usr/local/bin/craniod|$p/bin/craniod|g" "$p/share/cranio/systemd/craniod.service" >"$work/craniod.service"
  systemd-analyze verify "$work/craniod.service" >"$work/unit.log" 2>&1 || fail "the unit: $(cat "$work/unit.log")"
  if grep -v "Failed to connect to bus\|not found.*multi-user.target" "$work/unit.log" | grep -q .; then
    fail "systemd-analyze verify complained: $(cat "$work/unit.log")"
  fi
  for k in AmbientCapabilities=CAP_SYS_NICE LimitRTPRIO= NoNewPrivileges=yes ProtectSystem=strict StateDirectory=cranio; do
    grep -q "^$k" "$work/craniod.service" || fail "the unit lacks $k"
  done
else
  echo "install test: systemd-analyze not present: the unit's syntax is not checked" >&2
fi

# --check-config: usable, then three ways not to be, each named.
"$p/bin/craniod" --check-config --data-dir "$work/data" >"$work/check.out" || fail "check-config refused a good config: $(cat "$work/check.out")"
grep -q "plugin_dir $p/lib/cranio/plugins: 8 plugin files" "$work/check.out" || fail "check-config: $(cat "$work/check.out")"
mkdir "$work/empty"
touch "$work/a-file"
good="--data-dir $work/data"
for bad in "--data-dir $work/a-file/data|data_dir $work/a-file/data does not exist and cannot be created" \
  "$good --plugin-dir $work/empty|holds no .so" \
  "$good --igtl-bind 10.0.0.x|igtl_bind '10.0.0.x' is not an IP address"; do
  flags=${bad%%|*} want=${bad#*|}
  # shellcheck disable=SC2086
  if "$p/bin/craniod" --check-config $flags >/dev/null 2>"$work/err"; then
    fail "check-config accepted $flags"
  fi
  grep -q -- "$want" "$work/err" || fail "check-config on $flags said: $(cat "$work/err")"
done
[ ! -e "$work/data" ] || fail "check-config created the data folder"

# The installed craniod with no plugin, UI or cell flags.
"$p/bin/craniod" --port 0 --igtl-port 0 --data-dir "$work/data" --ready-file "$work/ready" \
  --initial-token-file "$work/token" --seed-phantom >"$work/out" 2>"$work/log" &
pid=$!
for _ in $(seq 1 200); do [ -f "$work/ready" ] && break; sleep 0.05; done
[ -f "$work/ready" ] || { cat "$work/log"; fail "the installed craniod did not start"; }
url="http://127.0.0.1:$(cat "$work/ready")"
auth="Authorization: Bearer $(cat "$work/token")"
# The UI is installed when it was built (./cranio setup builds it before the tests).
if [ -f "$(dirname "$0")/../../web-static/dist/index.html" ]; then
  page=$(curl -sf "$url/") || fail "the installed UI is not served"
  grep -q "<title>Cranio</title>" <<<"$page" || fail "the installed UI is not the Cranio page"
fi
plugins=$(curl -sf -H "$auth" "$url/api/v1/plugins")
for name in '"name":"sim"' '"name":"cma"' '"name":"spiral"' '"name":"projection"'; do
  grep -q "$name" <<<"$plugins" || fail "plugin $name not loaded: $plugins"
done
plan=$(curl -sf -H "$auth" -H 'Content-Type: application/json' -d '{"model_id":1,"center_mm":[0,0,71.3],"use_outer_normal":true,"radius_mm":3,"depth_per_turn_mm":1.5}' "$url/api/v1/plans")
jget() { python3 -c "import json,sys; print(json.load(sys.stdin)$1)"; }
plan_id=$(jget '["id"]' <<<"$plan")
session=$(curl -sf -H "$auth" -H 'Content-Type: application/json' -d "{\"plan_id\":$plan_id,\"realtime\":false}" "$url/api/v1/sessions") ||
  fail "no session: $(curl -s -H "$auth" -H 'Content-Type: application/json' -d "{\"plan_id\":$plan_id,\"realtime\":false}" "$url/api/v1/sessions")"
sid=$(jget '["id"]' <<<"$session")
curl -sf -H "$auth" -X POST "$url/api/v1/sessions/$sid/start" >/dev/null
for _ in $(seq 1 600); do
  state=$(curl -sf -H "$auth" "$url/api/v1/sessions/$sid" | jget '["state"]')
  case $state in done|aborted|fault) break ;; esac
  sleep 0.1
done
[ "$state" = done ] || fail "the session on the installed craniod ended $state: $(curl -s -H "$auth" "$url/api/v1/sessions/$sid" | head -c 600)"
# The cma plugin read the installed model, not the source tree's: spoil the installed copy and
# the next session is refused, naming it.
echo "not a model" >"$p/share/cranio/models/cma-craniotomy.cpm"
refused=$(curl -s -H "$auth" -H 'Content-Type: application/json' -d "{\"plan_id\":$plan_id,\"realtime\":false}" "$url/api/v1/sessions")
grep -q "share/cranio/models/cma-craniotomy.cpm" <<<"$refused" || fail "a spoilt installed model did not refuse the session: $refused"
curl -sf "$url/api/v1/health" >/dev/null || fail "craniod did not stay up"
echo "install test: all passed ($p)"
