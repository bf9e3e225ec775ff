#!/usr/bin/env bash
# The sanitizer build: AddressSanitizer (with LeakSanitizer) + UndefinedBehaviorSanitizer on
# everything the project builds, then the whole test suite (ctest) in build-asan/. Any sanitizer
# report fails: in the test binary itself and in the programs the end-to-end tests run
# (panoman, panoman-editor under xvfb-run), which inherit the options below from ctest.
# Usage: scripts/sanitize.sh            (run ./test.sh or scripts/install-deps.sh --tests first)
# Environment: JOBS (build and ctest parallelism, default: the number of CPUs).
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
jobs=${JOBS:-$(nproc)}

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

# No PANOMAN_WERROR here: with -fsanitize, g++ 12 warns -Wmaybe-uninitialized inside libstdc++'s
# <regex> (pulled in by CLI11), a known false positive of the instrumentation. ./test.sh builds
# the same sources with -Werror.
start=$(date +%s)
# -O2 with line tables only (-g1): reports get function names and file:line, and the build takes
# a quarter less time than with full debug information (core/fit.cpp: 63 s of CPU against 85 s).
optimise="-O2 -g1 -DNDEBUG"
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPANOMAN_BUILD_TESTS=ON \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="$optimise" -DCMAKE_C_FLAGS_RELWITHDEBINFO="$optimise" \
  -DPANOMAN_SANITIZE=ON
cmake --build build-asan -j"$jobs"
built=$(date +%s)
ctest --test-dir build-asan --output-on-failure -j"$jobs"
end=$(date +%s)
echo "sanitize.sh: build $((built - start)) s, tests $((end - built)) s, all tests passed with" \
  "no sanitizer report"
