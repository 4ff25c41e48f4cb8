#!/usr/bin/env bash
# The store's tests again, on PostgreSQL: starts a throw-away cluster in a temporary folder (as
# an unprivileged user; `nobody` when run as root), points the tests at it with
# CRANIO_TEST_POSTGRES (tests/unit/test_database.h: every test folder gets a database of its
# own), runs the storage unit tests and the integration suites that use the store, and removes
# the cluster. Without a PostgreSQL server binary it says so and exits 77 (ctest: skipped).
#   run_on_postgres.sh BUILD_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
bindir=$(ls -d /usr/lib/postgresql/*/bin 2>/dev/null | sort -V | tail -1 || true)
if [ -z "$bindir" ] || [ ! -x "$bindir/initdb" ]; then
  echo "postgres tests: SKIPPED: no PostgreSQL server here (apt-get install postgresql-15)" >&2
  exit 77
fi
work=$(mktemp -d /tmp/cranio-pg-XXXXXX)
as=()
if [ "$(id -u)" -eq 0 ]; then
  chown nobody "$work"
  as=(runuser -u nobody --)
fi
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
cleanup() {
  "${as[@]}" "$bindir/pg_ctl" -D "$work/data" -m immediate stop >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT
"${as[@]}" "$bindir/initdb" -D "$work/data" -U cranio --auth=trust -E UTF8 --no-sync >"$work/initdb.log" 2>&1 ||
  { cat "$work/initdb.log"; exit 1; }
# fsync off: a throw-away cluster; the server listens on loopback only.
"${as[@]}" "$bindir/pg_ctl" -D "$work/data" -l "$work/server.log" -w -o \
  "-p $port -k $work -c listen_addresses=127.0.0.1 -c fsync=off -c max_connections=200" start >/dev/null ||
  { cat "$work/server.log"; exit 1; }
echo "postgres tests: PostgreSQL $("$bindir/postgres" --version | awk '{print $3}') on 127.0.0.1:$port"
export CRANIO_TEST_POSTGRES="postgresql://cranio@127.0.0.1:$port/"

"$build/tests/unit/unit_tests" --gtest_brief=1 \
  --gtest_filter='Database.*:TokenStore.*:Tokens.*:AuditLog.*'
# The suites that keep state in the store (Tls, Igtl, Abuse, Limits, ChildParsers and
# RealAnatomy exercise transport, parsers and simulation, not the store).
"$build/tests/integration/integration_tests" --gtest_brief=1 \
  --gtest_filter='ApiTest.*:AuthTest.*:SessionTest.*:SessionRestart.*:PlanningTest.*:Lifecycle.*:WebSocketTest.*:RegistrationApi.*:SeedPhantom.*:Fleet.*:HostileInput.*:MotionSafety.*'

# The store heals after the database restarts: a craniod on PostgreSQL answers before, and
# after a restart of the server its next request reconnects (no craniod restart).
"$bindir/createdb" -h 127.0.0.1 -p "$port" -U cranio reconnect
mkdir -p "$work/craniod"
"$build/server/craniod" --port 0 --igtl-port 0 --data-dir "$work/craniod/data" \
  --database "${CRANIO_TEST_POSTGRES}reconnect" --ready-file "$work/craniod/ready" \
  --initial-token-file "$work/craniod/token" >"$work/craniod/out" 2>"$work/craniod/log" &
craniod=$!
trap 'kill $craniod 2>/dev/null || true; cleanup' EXIT
for _ in $(seq 1 200); do [ -f "$work/craniod/ready" ] && break; sleep 0.05; done
[ -f "$work/craniod/ready" ] || { cat "$work/craniod/log"; echo "postgres tests: craniod did not start" >&2; exit 1; }
url="http://127.0.0.1:$(cat "$work/craniod/ready")/api/v1/tokens"
auth="Authorization: Bearer $(cat "$work/craniod/token")"
curl -sf -H "$auth" "$url" >/dev/null || { echo "postgres tests: tokens not listed before the restart" >&2; exit 1; }
"${as[@]}" "$bindir/pg_ctl" -D "$work/data" -m fast -w restart -o \
  "-p $port -k $work -c listen_addresses=127.0.0.1 -c fsync=off -c max_connections=200" >/dev/null
code=$(curl -s -o "$work/craniod/after" -w '%{http_code}' -H "$auth" "$url")
[ "$code" = 200 ] || { echo "postgres tests: after the database restart: $code $(cat "$work/craniod/after")" >&2; exit 1; }
grep -q '"role":"admin"' "$work/craniod/after" || { echo "postgres tests: $(cat "$work/craniod/after")" >&2; exit 1; }
echo "postgres tests: craniod reconnected after the database restarted"
