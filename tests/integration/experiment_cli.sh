#!/usr/bin/env bash
# cranio-experiment as a script would call it: one small oracle-perception trial per executor
# (with its random registration error, CT bias and feed) gives the comparison — Algorithm 2
# leaves less bone than stopping (≤ 0.3 mm), neither touches the dura — JSON output, and bad
# arguments a message and exit 2.
set -euo pipefail
experiment=$1 eval=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$experiment" --trials 1 --seed 3 --perception oracle --radius-min 3 --radius-max 3 --pitch 1.0 \
  --executors projection,stop --json >"$work/r.json" 2>/dev/null || fail "cranio-experiment failed"
python3 - "$work/r.json" <<'PY' || fail "unexpected outcome: $(cat "$work/r.json")"
import json, sys
r = json.load(open(sys.argv[1]))
s = {x["executor"]: x for x in r["summary"]}
assert s["projection"]["trials"] == 1 and s["projection"]["dural_injury"] == 0, s
assert s["projection"]["residual_mean_mm"] <= 0.3, s
assert s["stop"]["dural_injury"] == 0 and s["stop"]["residual_mean_mm"] > s["projection"]["residual_mean_mm"], s
assert len(r["trials"]) == 2
# One measure for all of it (issue #14): failure causes, overshoot p99, latency quantiles, and
# perception's through-signal per regime.
p = s["projection"]
assert set(p["failures"]) == {"premature", "shell_left", "no_breakthrough"}, p
assert sum(p["failures"].values()) == p["trials"] - p["flap_free"], p
for k in ("overshoot_p99_mm", "residual_max_worst_mm", "latency_median_ms", "latency_p95_ms"):
    assert k in p, k
assert p["perception_by_regime"]["T_main"]["cycles"] > 0, p
assert all(t["failure"] in ("", "premature", "shell_left", "no_breakthrough") for t in r["trials"])
# Premature calls counted apart when they left more bone than a free flap may keep, and the
# residual under the groove per degree.
assert 0 <= p["premature_over_0_5_mm"] <= p["premature"], p
assert all(len(t["residual_profile_mm"]) == 360 for t in r["trials"])
# Where an injury happened (none here: null), when the ball's lowest point first went through
# (the local breakthrough: a column through, so never before the first exposure), and what was
# milled.
assert all(t["injury"] is None for t in r["trials"]), r["trials"]
for t in r["trials"]:
    assert t["truth_source"] == "phantom", t
    if t["tip_through_time_s"] >= 0:
        assert 0 <= t["breakthrough_time_s"] <= t["tip_through_time_s"], t
assert any(t["tip_through_time_s"] >= 0 for t in r["trials"]), r["trials"]
PY
"$experiment" --trials 1 --seed 3 --perception oracle --radius-min 3 --radius-max 3 --pitch 1.0 \
  --executors open_loop 2>/dev/null | grep -q "^| open_loop | 1 |" || fail "no table row"

# A closed-loop run with the shipped craniotomy network, recorded, then replayed offline:
# cranio-eval --replay must reproduce every live decision.
"$experiment" --trials 1 --seed 7 --radius-min 3 --radius-max 3 --pitch 1.0 --executors projection \
  --record "$work/rec" >/dev/null 2>&1 || fail "recorded run failed"
[ -f "$work/rec/projection-7.crec" ] || fail "no recording written"
"$eval" --data "$work/rec" --model "$(dirname "$0")/../../models/cma-craniotomy.cpm" --replay >"$work/replay.md" \
  || fail "replay differs from the live run: $(cat "$work/replay.md")"
grep -q "| projection-7.crec | [0-9]* | 100.0 |" "$work/replay.md" || fail "replay table: $(cat "$work/replay.md")"

set +e
"$experiment" --executors sideways 2>"$work/err"; rc=$?
[ $rc -eq 2 ] && grep -q "strategy must be" "$work/err" || fail "bad executor: rc $rc $(cat "$work/err")"
"$experiment" --trials 0 2>/dev/null; rc=$?
[ $rc -eq 2 ] || fail "--trials 0: rc $rc"
"$experiment" --trials 1 --perception /nonexistent.cpm 2>"$work/err"; rc=$?
[ $rc -eq 1 ] && grep -q "cannot open" "$work/err" || fail "missing model: rc $rc $(cat "$work/err")"
"$experiment" --trials 1 --executor-params '{"ring_fraction": 2}' 2>"$work/err"; rc=$?
[ $rc -eq 2 ] && grep -q "ring_fraction" "$work/err" || fail "bad executor parameter: rc $rc $(cat "$work/err")"
"$experiment" --trials 1 --executor-params '[1' 2>"$work/err"; rc=$?
[ $rc -eq 2 ] && grep -q "JSON object" "$work/err" || fail "bad executor JSON: rc $rc $(cat "$work/err")"
echo "experiment cli: all passed"
