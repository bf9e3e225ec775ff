#pragma once
// CHOLMOD's supernodal factorisation (the shell solver) starts one OpenMP thread per logical CPU
// it sees, regardless of OMP_NUM_THREADS, and on this 2-core machine runs ~3x slower for it
// (DESIGN.md §7). libgomp reads OMP_THREAD_LIMIT once, when it is loaded, so a program that
// wants the limit must have it in its environment from the start: re-execute once with it set.
#include <unistd.h>

#include <cstdlib>

namespace panoman::app {

/// Call first in main(). Unless OMP_THREAD_LIMIT is already set (by the user or by an earlier
/// call), sets it to 1 and re-executes the program with the same arguments; if that fails the
/// program simply goes on (only slower).
inline void limitOpenMpThreads(char** argv) {
  if (std::getenv("OMP_THREAD_LIMIT") != nullptr) return;
  if (setenv("OMP_THREAD_LIMIT", "1", 1) != 0) return;
  execv("/proc/self/exe", argv);
}

}  // namespace panoman::app
