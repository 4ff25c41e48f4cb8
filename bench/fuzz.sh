#!/bin/bash
# Builds the libFuzzer harnesses (fuzz/, clang-14, ASan + UBSan) and runs each on its corpus.
#   bench/fuzz.sh [SECONDS=600] [OUT]       (FUZZ_BUILD: the build folder, default build-fuzz)
# First every input that once crashed a harness (fuzz/regressions/<target>/) is run again:
# one that still crashes fails the run. `./cranio test` runs this for 10 s per target: then
# (SECONDS < 60) a new finding is printed as a warning with its reproducer, and only a fixed
# crash that is back fails, so that CI is not failed at random by a 10 s search.
# FUZZ_TARGETS: the harnesses to run (default all).
# Seeds come from ../shared/data and the tests (fuzz/seeds.sh); what a run adds is kept in
# build-fuzz/corpus. Writes a table: target, executions, coverage, crashes. Exits non-zero if
# any target crashed (its reproducer stays in build-fuzz/crashes/<target>/).
# Without clang++-14 it says so and exits 0: the g++ build does not need it.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
seconds="${1:-600}"
out="${2:-}"
if ! command -v clang++-14 >/dev/null; then
  echo "fuzz: clang++-14 is not installed; fuzzers skipped (apt-get install clang-14)"
  exit 0
fi
build="${FUZZ_BUILD:-$here/build-fuzz}"
cmake -S "$here/fuzz" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo >"$build.configure.log" 2>&1 || {
  cat "$build.configure.log"; exit 1; }
ninja -C "$build" -j"${FUZZ_JOBS:-2}" >"$build.build.log" 2>&1 || { tail -50 "$build.build.log"; exit 1; }
"$here/fuzz/seeds.sh" "$build/corpus"
read -r -a targets <<<"${FUZZ_TARGETS:-fuzz_model_import fuzz_point_cloud fuzz_recording fuzz_fri_codec fuzz_url fuzz_json_body}"
smoke=0
[ "$seconds" -lt 60 ] && smoke=1
table="| target | seconds | executions | coverage (edges) | corpus | crashes |
|---|---|---|---|---|---|"
failed=0
export ASAN_OPTIONS="detect_leaks=0:allocator_may_return_null=1:max_allocation_size_mb=2048"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
for t in "${targets[@]}"; do
  if compgen -G "$here/fuzz/regressions/$t/*" >/dev/null; then
    if ! "$build/$t" "$here"/fuzz/regressions/$t/* >"$build/$t.regressions.log" 2>&1; then
      echo "fuzz: $t: a fixed crash is back:"; grep -m5 -E "ERROR|SUMMARY|runtime error" "$build/$t.regressions.log"
      failed=1
    fi
  fi
  mkdir -p "$build/crashes/$t" "$build/corpus/$t"
  log="$build/$t.log"
  set +e
  "$build/$t" "$build/corpus/$t" -max_total_time="$seconds" -rss_limit_mb=2048 -timeout=20 \
    -max_len=1048576 -artifact_prefix="$build/crashes/$t/" -print_final_stats=1 >"$log" 2>&1
  rc=$?
  set -e
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo "?")
  corpus=$(find "$build/corpus/$t" -type f | wc -l)
  crashes=$(find "$build/crashes/$t" -type f | wc -l)
  if [ "$rc" -ne 0 ] && [ "$smoke" -eq 1 ]; then
    echo "fuzz: warning: $t found something new in a short run; reproduce with $build/$t $build/crashes/$t/*"
  elif [ "$rc" -ne 0 ]; then
    failed=1
  fi
  table+="
| $t | $seconds | $execs | $cov | $corpus | $crashes |"
  echo "fuzz: $t: $execs runs, $cov edges, $crashes crashes (exit $rc)"
  [ "$rc" -ne 0 ] && grep -m5 -E "ERROR|SUMMARY|runtime error" "$log" || true
done
echo "$table"
[ -n "$out" ] && { echo "Fuzzing $(date -u +%F) on $(nproc) cores, ${seconds} s per target"; echo; echo "$table"; } >"$out"
exit $failed
