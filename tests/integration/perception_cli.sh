#!/usr/bin/env bash
# cranio-train and cranio-eval as a script would call them: a tiny train → evaluate round trip
# (every output a user relies on), and bad input getting a message and a non-zero exit.
set -euo pipefail
sim=$1 train=$2 eval=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
export OMP_NUM_THREADS=1

"$sim" plates --count 3 --seed 31 --out "$work/train" 2>/dev/null
"$sim" plates --count 2 --seed 61 --out "$work/test" 2>/dev/null
"$train" --data "$work/train" --out "$work/m.cpm" --epochs 1 --max-batches 3 --batch 32 \
  --net '{"d_model": 16, "heads": 2, "window": 12}' --checkpoints "$work/ckpt" 2>"$work/train.err" \
  || fail "cranio-train failed: $(cat "$work/train.err")"
grep -q "epoch 1/1" "$work/train.err" || fail "no progress bar"
grep -q "val acc" "$work/train.err" || fail "progress shows no validation accuracy"
[ -f "$work/ckpt/epoch-1.cpm" ] || fail "no checkpoint"
"$train" --data "$work/train" --out "$work/t.cpm" --detector threshold 2>/dev/null || fail "threshold tuning failed"
"$eval" --data "$work/test" --model tiny="$work/m.cpm" --model "$work/t.cpm" --out "$work/eval" >"$work/table.md" \
  || fail "cranio-eval failed"
grep -q "^| tiny | yes |" "$work/table.md" || fail "table has no ABF row: $(cat "$work/table.md")"
grep -q "^| t | no |" "$work/table.md" || fail "table has no baseline row"
for f in table.md results.json confusion-tiny.svg trial-tiny.svg confusion-t.svg; do
  [ -s "$work/eval/$f" ] || fail "cranio-eval --out wrote no $f"
done
"$eval" --data "$work/test" --model "$work/m.cpm" --json >"$work/r.json"
grep -q '"with_abf"' "$work/r.json" || fail "--json has no ABF scores"

set +e
"$train" --out "$work/x.cpm" 2>"$work/err"; rc=$?
[ $rc -eq 2 ] && grep -q -- "--data is required" "$work/err" || fail "missing --data: rc $rc"
"$train" --data /nonexistent --out "$work/x.cpm" 2>"$work/err"; rc=$?
[ $rc -eq 1 ] && grep -q "not a folder" "$work/err" || fail "missing folder: rc $rc $(cat "$work/err")"
"$train" --data "$work/train" --out "$work/x.cpm" --net '{"d_model": 30, "heads": 4}' 2>"$work/err"; rc=$?
[ $rc -eq 1 ] && grep -q "multiple of net.heads" "$work/err" || fail "bad --net: rc $rc $(cat "$work/err")"
echo "garbage" >"$work/bad.cpm"
"$eval" --data "$work/test" --model "$work/bad.cpm" 2>"$work/err"; rc=$?
[ $rc -eq 1 ] && grep -q "bad magic" "$work/err" || fail "garbage model: rc $rc $(cat "$work/err")"
"$eval" --data "$work/test" 2>"$work/err"; rc=$?
[ $rc -eq 2 ] || fail "no --model: rc $rc"
echo "perception cli: all passed"
