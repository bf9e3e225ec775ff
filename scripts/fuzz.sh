#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz (clang, ASan + UBSan) in build-fuzz/ and runs each
# on a copy of its seed corpus (the repository stays clean) for SECONDS_PER_TARGET seconds
# (default 60) or, with --runs N, until N executions or SECONDS_PER_TARGET, whichever comes
# first. With --budget S the whole fuzzing takes about S seconds of wall time instead: each
# target's share of S x FUZZ_PARALLEL (model gets twice the others'). Prints one line per target
# (executions, final corpus; with --runs, whether it reached N); exits 1 if any target found a
# crash, a leak, a hang or a sanitizer report (its log and the input that did it are in
# build-fuzz/fuzz/<target>/). At most 18 x SECONDS_PER_TARGET / FUZZ_PARALLEL plus the build
# (17 targets; model gets twice the time).
# build-fuzz/ is the shared sanitizer build: after scripts/sanitize.sh (which builds the fuzz
# targets with the unit tests) nothing is compiled again.
# Usage: scripts/fuzz.sh [--runs N] [--budget S | SECONDS_PER_TARGET]
#   FUZZ_JOBS=N      build jobs (default: the number of CPUs)
#   FUZZ_PARALLEL=N  targets fuzzed at the same time (default: the number of CPUs)
set -euo pipefail
cd "$(dirname "$0")/.."
usage="usage: scripts/fuzz.sh [--runs N] [--budget S | SECONDS_PER_TARGET]  (whole numbers > 0)"
whole() { [[ "$1" =~ ^[1-9][0-9]*$ ]]; }
runs=0
budget=0
seconds=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --runs) whole "${2:-}" || { echo "$usage" >&2; exit 2; }; runs=$2; shift 2 ;;
    --budget) whole "${2:-}" || { echo "$usage" >&2; exit 2; }; budget=$2; shift 2 ;;
    *) { whole "$1" && [[ -z $seconds ]]; } || { echo "$usage" >&2; exit 2; }; seconds=$1; shift ;;
  esac
done
if [[ $budget -gt 0 && -n $seconds ]]; then
  echo "$usage" >&2
  exit 2
fi
jobs="${FUZZ_JOBS:-$(nproc)}"
parallel="${FUZZ_PARALLEL:-$(nproc)}"
if ! [[ "$parallel" =~ ^[1-9][0-9]*$ ]]; then
  echo "error: FUZZ_PARALLEL must be a whole number > 0, not '$parallel'" >&2
  exit 2
fi
units=18  # 17 targets, model counts twice (the targets list below)
if [[ $budget -gt 0 ]]; then
  seconds=$(( budget * parallel / units ))
  [[ $seconds -ge 1 ]] || seconds=1
fi
seconds=${seconds:-60}

scripts/install-deps.sh --fuzz
mkdir -p build-fuzz
# -O2 with line tables only (-g1): reports get file:line, and the build is a quarter faster
# than with full debug information.
optimise="-O2 -g1 -DNDEBUG"
# A new build-fuzz/ gets no unit tests (they need GoogleTest and Node.js); one that
# scripts/sanitize.sh configured keeps them, and its objects are reused as they are.
tests=()
[[ -f build-fuzz/CMakeCache.txt ]] || tests=(-DPANOMAN_BUILD_TESTS=OFF)
CC=clang CXX=clang++ cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$optimise" -DCMAKE_C_FLAGS_RELWITHDEBINFO="$optimise" \
  -DPANOMAN_FUZZ=ON "${tests[@]}" >build-fuzz/configure.log
echo "Building the fuzz targets (build-fuzz/build.log)"
if ! cmake --build build-fuzz -j"$jobs" --target fuzz_targets >build-fuzz/build.log 2>&1; then
  tail -n 30 build-fuzz/build.log >&2
  echo "error: the fuzz build failed; see build-fuzz/build.log" >&2
  exit 1
fi

# target:max_len:time. Inputs grow to max_len bytes (the seeds fit well inside); a target gets
# time x SECONDS_PER_TARGET. model gets twice the time: it runs at about a third of the others'
# rate (its inputs are whole models, each checked and, when it loads, blended).
targets=(npz:16384:1 model:32768:2 obj:4096:1 ply:4096:1 off:4096:1 stl:4096:1 glb:8192:1 fit_targets:4096:1
  session:4096:1 editor_script:4096:1 bvh:8192:1 mh_target:4096:1 mh_targets_npz:8192:1
  mh_base_mesh:4096:1
  mh_skeleton:4096:1 mh_weights:4096:1 mh_modifiers:4096:1 mh_clothes:4096:1
  face_poseunits:4096:1 pose_preset:4096:1)
# A sanitizer report aborts (the build passes -fno-sanitize-recover); leaks are checked at the
# end of each input and at exit.
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:allocator_may_return_null=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"

# Runs one target (name:max_len:time) and writes its line and status to
# build-fuzz/fuzz/<name>/result.
fuzz_one() {
  local name max_len factor
  IFS=: read -r name max_len factor <<<"$1"
  local work="build-fuzz/fuzz/$name"
  rm -rf "$work"
  mkdir -p "$work/corpus" "$work/artifacts" "$work/tmp"
  cp tests/fuzz/corpus/"$name"/* "$work/corpus/"
  local seeds rc=0 start=$SECONDS
  seeds=$(find "$work/corpus" -type f | wc -l)
  TMPDIR="$work/tmp" "build-fuzz/bin/${name}_fuzz" "$work/corpus" \
    -max_total_time="$((seconds * factor))" -runs="$((runs > 0 ? runs : -1))" \
    -print_final_stats=1 -rss_limit_mb=2048 -max_len="$max_len" \
    -timeout=10 -artifact_prefix="$work/artifacts/" >"$work/fuzz.log" 2>&1 || rc=$?
  local took=$((SECONDS - start)) execs files bytes status=ok
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/fuzz.log" | tail -n 1)
  files=$(find "$work/corpus" -type f | wc -l)
  bytes=$(find "$work/corpus" -type f -printf '%s\n' | awk '{s += $1} END {print s + 0}')
  if [[ $rc -ne 0 ]] || grep -aqE 'ERROR: (AddressSanitizer|LeakSanitizer|libFuzzer)|runtime error:|==[0-9]+== ?ERROR|deadly signal|Timeout after' "$work/fuzz.log"; then
    status=FAILED
  fi
  local reached=""
  if [[ $runs -gt 0 && $status == ok ]]; then
    if [[ ${execs:-0} -ge $runs ]]; then reached=", reached $runs"; else reached=", short of $runs"; fi
  fi
  printf '%-14s %-6s %10s executions in %4s s%s, corpus %s -> %s files (%s bytes)\n' \
    "$name" "$status" "${execs:-?}" "$took" "$reached" "$seeds" "$files" "$bytes" >"$work/result"
  if [[ $status == FAILED ]]; then
    grep -a -m 3 -E 'ERROR|runtime error|deadly signal|Timeout|panoman::Error message' "$work/fuzz.log" >>"$work/result" || true
    ls "$work/artifacts" | sed "s|^|  input: $work/artifacts/|" >>"$work/result"
  fi
}

if [[ $runs -gt 0 ]]; then
  echo "Fuzzing ${#targets[@]} targets to $runs executions or ${seconds} s each, ${parallel} at a time"
else
  echo "Fuzzing ${#targets[@]} targets for ${seconds} s each, ${parallel} at a time"
fi
running=0
for entry in "${targets[@]}"; do
  if [[ $running -ge $parallel ]]; then
    wait -n || true
    running=$((running - 1))
  fi
  fuzz_one "$entry" &
  running=$((running + 1))
done
wait
failed=0
for entry in "${targets[@]}"; do
  result="build-fuzz/fuzz/${entry%%:*}/result"
  if [[ ! -f $result ]]; then
    echo "${entry%%:*}: no result (the fuzzer did not finish)" >&2
    failed=1
    continue
  fi
  cat "$result"
  grep -q ' FAILED ' "$result" && failed=1
done
if [[ $failed -ne 0 ]]; then
  echo "error: fuzzing found bugs; see build-fuzz/fuzz/<target>/fuzz.log" >&2
  exit 1
fi
echo "Fuzzing found nothing"
