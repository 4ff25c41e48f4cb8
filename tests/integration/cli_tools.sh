#!/usr/bin/env bash
# The command-line tools as a script would call them: exit codes and outputs.
set -euo pipefail
phantom=$1 planner=$2 shared=$3 sim=$4 camera=$5 regeval=$6 ringcal=$7
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*"; exit 1; }

"$phantom" --out "$work/skull.stl" --rings 60 --segments 120 --info >"$work/info.json"
grep -q '"triangles":28320' "$work/info.json" || fail "phantom size: $(cat "$work/info.json")"

"$planner" "$work/skull.stl" --center 0,0,71 --radius 10 --depth-per-turn 0.5 --tilt 75 \
  --json --out "$work/plan.json"
grep -q '"n_turns"' "$work/plan.json" || fail "no plan JSON"
"$planner" "$work/skull.stl" --center 0,0,71 --csv aux --out "$work/aux.csv"
head -1 "$work/aux.csv" | grep -q '^x_mm,y_mm,z_mm,qw,qx,qy,qz,phi_rad,alpha,turn,xi,clearance_mm$' || fail "csv header"
[ "$(wc -l <"$work/aux.csv")" -gt 50 ] || fail "aux too short"

set +e
"$planner" "$work/skull.stl" --center 0,0 2>"$work/err"; rc=$?
[ $rc -eq 2 ] && grep -q "three numbers" "$work/err" || fail "bad --center: rc $rc $(cat "$work/err")"
"$planner" "$work/skull.stl" --center 0,0,71 --radius 1 2>"$work/err"; rc=$?
[ $rc -eq 3 ] && grep -q "radius_mm" "$work/err" || fail "small radius: rc $rc $(cat "$work/err")"
"$planner" "$shared/meshes/skull-outer-lowres.obj" --center 0,14,0 --radius 10 2>"$work/err"; rc=$?
[ $rc -eq 3 ] && grep -q "unknown_unit" "$work/err" || fail "unitless obj: rc $rc"
"$planner" "$shared/meshes/skull-outer-lowres.obj" --unit cm --center 0,139,0 --axis 0,1,0 2>"$work/err"; rc=$?
[ $rc -eq 3 ] && grep -q "no_inner_surface" "$work/err" || fail "outer-only: rc $rc $(cat "$work/err")"
"$planner" /nonexistent.stl --center 0,0,0 2>/dev/null; rc=$?
[ $rc -eq 2 ] || fail "missing file: rc $rc"
"$sim" plates --count 2 --seed 9 --out "$work/ds" 2>"$work/sim.err"
[ -f "$work/ds/plate-9.crec" ] && [ -f "$work/ds/plate-10.crec" ] || fail "cranio-sim wrote no recordings"
grep -q '"breakthrough_time_s"' "$work/ds/index.json" || fail "cranio-sim index has no truth"
"$sim" plates --count 2 --seed 9 --out "$work/ds2" 2>/dev/null
cmp -s "$work/ds/plate-9.crec" "$work/ds2/plate-9.crec" || fail "cranio-sim is not deterministic by seed"
"$sim" plot "$work/ds/plate-9.crec" --out "$work/p.svg" || fail "cranio-sim plot failed"
grep -q "4 breakthrough" "$work/p.svg" || fail "plot has no label legend"
"$sim" plot "$work/aux.csv" --out "$work/q.svg" 2>/dev/null && fail "plotted a CSV as a recording"
"$sim" spirals --count 1 --seed 3 --radius 3 --pitch 1.5 --v-set 4 --out "$work/sp" 2>/dev/null || fail "cranio-sim spirals failed"
grep -q '"flap_free"' "$work/sp/index.json" || fail "spiral index has no truth"
"$sim" plates --out "$work/x" --count 0 2>/dev/null; rc=$?
[ $rc -eq 2 ] || fail "cranio-sim accepted --count 0: rc $rc"
# The ring calibration from plates of known thickness, as executor parameters.
"$sim" plates --count 4 --seed 40 --out "$work/cal" 2>/dev/null || fail "cranio-sim plates for the calibration"
"$ringcal" --data "$work/cal" --json >"$work/cal.json" || fail "cranio-ring-calibrate failed"
python3 -c "import json,sys; p=json.load(open(sys.argv[1]))['executor_params']; sys.exit(0 if abs(p['ring_gain_at_0']-50)<7.5 and abs(p['ring_decay_mm']-0.8)<0.08 else 1)" \
  "$work/cal.json" || fail "ring calibration: $(cat "$work/cal.json")"
"$ringcal" --data "$work/sp" 2>"$work/err"; rc=$?
[ $rc -eq 1 ] && grep -q "not a plate" "$work/err" || fail "calibrated on a spiral: rc $rc $(cat "$work/err")"
"$ringcal" --data "$work/nothing" 2>"$work/err"; rc=$?
[ $rc -eq 1 ] && grep -q "not a folder" "$work/err" || fail "missing --data folder: rc $rc"
"$camera" --out "$work/a.pcd" --skull anatomical --skull-seed 5 --hd --mesh-out "$work/a.stl" \
  >"$work/a.json" || fail "cranio-camera --skull anatomical failed"
grep -q '"anatomical phantom 5"' "$work/a.json" || fail "camera JSON names no skull"
[ -s "$work/a.stl" ] && [ -s "$work/a.pcd" ] || fail "cranio-camera wrote no mesh or cloud"
"$camera" --out "$work/b.pcd" --skull egg 2>/dev/null; rc=$?
[ $rc -eq 2 ] || fail "cranio-camera accepted --skull egg: rc $rc"
"$regeval" --views 2 --skulls real --seed 990000 --threads 1 --jsonl "$work/v.jsonl" >"$work/eval.json" \
  || fail "cranio-registration-eval failed"
python3 -c "import json,sys; d=json.load(open(sys.argv[1]))['real']; sys.exit(0 if d['within_0_5_mm'] == 1.0 and d['acceptable_with_error_over_2_mm'] == 0 else 1)" \
  "$work/eval.json" || fail "registration eval on the real skull: $(cat "$work/eval.json")"
[ "$(wc -l <"$work/v.jsonl")" -eq 2 ] || fail "eval wrote no line per view"
"$regeval" --views 1 --skulls ct --seed 990100 --threads 1 >"$work/ct.json" \
  || fail "cranio-registration-eval on headsq.mha failed"
python3 -c "import json,sys; d=json.load(open(sys.argv[1]))['ct']; sys.exit(0 if d['within_0_5_mm'] == 1.0 else 1)" \
  "$work/ct.json" || fail "registration eval on the real CT: $(cat "$work/ct.json")"
"$regeval" --views 2 --skulls bogus 2>/dev/null; rc=$?
[ $rc -eq 2 ] || fail "cranio-registration-eval accepted --skulls bogus: rc $rc"
echo "cli tools: all passed"
