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
///
/// The re-execution also asks glibc's malloc for transparent huge pages on its large blocks
/// (GLIBC_TUNABLES=glibc.malloc.hugetlb=1, glibc >= 2.35, unless the user set GLIBC_TUNABLES):
/// loading the built-in model touches ~0.5 GB of fresh memory, and on this virtual machine the
/// page faults of 4 KiB pages cost more than reading the file — 1.8 s against 0.2-0.6 s to load
/// the model and build its evaluator (the editor's start-up).
inline void limitOpenMpThreads(char** argv) {
  if (std::getenv("OMP_THREAD_LIMIT") != nullptr) return;
  if (setenv("OMP_THREAD_LIMIT", "1", 1) != 0) return;
  if (std::getenv("GLIBC_TUNABLES") == nullptr)
    setenv("GLIBC_TUNABLES", "glibc.malloc.hugetlb=1", 1);
  execv("/proc/self/exe", argv);
}

}  // namespace panoman::app
