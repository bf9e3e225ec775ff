#!/usr/bin/env bash
# The sanitizer suite: AddressSanitizer (with LeakSanitizer) + UndefinedBehaviorSanitizer.
#
#   scripts/sanitize.sh         the unit tests (panoman_unit_tests: the whole library, the
#                               readers, the render math and the editor's model) in the shared
#                               sanitizer build build-fuzz/ (clang, -DPANOMAN_FUZZ=ON
#                               -DPANOMAN_BUILD_TESTS=ON), which also builds the fuzz targets,
#                               so scripts/fuzz.sh after it compiles nothing again. CI runs this.
#   scripts/sanitize.sh --all   the whole suite, the end-to-end tests of the programs included
#                               (panoman, panoman-editor under Xvfb), in build-asan/ (g++,
#                               -DPANOMAN_SANITIZE=ON). Slow on 2 cores (a build of about 25 min,
#                               model training 8-14x slower than in Release): not in CI, whose
#                               Release suite runs the end-to-end tests.
#
# Any sanitizer report fails the run: in the test binary and, with --all, in the programs the
# end-to-end tests run, which inherit the options below from ctest.
# Environment: JOBS (build and ctest parallelism, default: the number of CPUs).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
jobs=${JOBS:-$(nproc)}
all=false
case "${1:-}" in
  "") ;;
  --all) all=true ;;
  *) echo "usage: scripts/sanitize.sh [--all]" >&2; exit 2 ;;
esac
[[ $# -le 1 ]] || { echo "usage: scripts/sanitize.sh [--all]" >&2; exit 2; }

if $all; then
  scripts/install-deps.sh --tests
else
  scripts/install-deps.sh --tests --fuzz
fi

# A sanitizer report ends the process with exit code 86: none of our programs or tests exits with
# it (ours use 0, 1 and 2), so a report in a child process cannot pass for an expected failure.
# No abort_on_error: a SIGABRT would also fail the tests, but an exit code is easier to read.
code=86
asan=(detect_leaks=1 halt_on_error=1 abort_on_error=0 exitcode=$code
      check_initialization_order=1 strict_init_order=1 detect_stack_use_after_return=1
      detect_invalid_pointer_pairs=0 allocator_may_return_null=0)
ubsan=(halt_on_error=1 print_stacktrace=1 exitcode=$code
       suppressions="$root/tests/sanitizers/ubsan.supp")
lsan=(suppressions="$root/tests/sanitizers/lsan.supp" print_suppressions=0)
join() { local IFS=:; echo "$*"; }
export ASAN_OPTIONS=$(join "${asan[@]}")
export UBSAN_OPTIONS=$(join "${ubsan[@]}")
export LSAN_OPTIONS=$(join "${lsan[@]}")

start=$(date +%s)
# -O2 with line tables only (-g1): reports get function names and file:line, and the build takes
# a quarter less time than with full debug information (core/solve/fit.cpp: 63 s of CPU against 85 s).
optimise="-O2 -g1 -DNDEBUG"
if $all; then
  # No PANOMAN_WERROR here: with -fsanitize, g++ 12 warns -Wmaybe-uninitialized inside
  # libstdc++'s <regex> (pulled in by CLI11), a known false positive of the instrumentation.
  # ./test.sh builds the same sources with -Werror.
  dir=build-asan
  cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPANOMAN_BUILD_TESTS=ON \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$optimise" -DCMAKE_C_FLAGS_RELWITHDEBINFO="$optimise" \
    -DPANOMAN_SANITIZE=ON
else
  # The same configuration as scripts/fuzz.sh's (CMakeLists.txt, PANOMAN_FUZZ), with the tests.
  dir=build-fuzz
  CC=clang CXX=clang++ cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$optimise" -DCMAKE_C_FLAGS_RELWITHDEBINFO="$optimise" \
    -DPANOMAN_FUZZ=ON -DPANOMAN_BUILD_TESTS=ON
fi
cmake --build "$dir" -j"$jobs"
built=$(date +%s)
ctest --test-dir "$dir" --output-on-failure -j"$jobs"
end=$(date +%s)
echo "sanitize.sh: build $((built - start)) s, tests $((end - built)) s, all tests passed with" \
  "no sanitizer report"
