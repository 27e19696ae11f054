// Memory for the run logs' columns, reused from run to run. A run's log (a few columns of rows x
// width doubles: about 1 MB for the 5 s paper run at 1 ms) is handed to numpy without a copy and
// freed when Python drops the arrays. Allocated afresh, every page of it is a page fault on first
// write (and with a batch on several threads glibc's thread arenas give their freed heaps back to
// the kernel, so every run of the next batch faults again: about 230 faults, 0.3-0.5 ms of kernel
// time per paper run on a 2-core VM). The pool keeps the blocks of dropped logs (up to a bound)
// and gives them to the next runs' columns of the same size, already mapped.
#pragma once

#include <cstddef>
#include <new>
#include <utility>
#include <vector>

namespace sf {

// A block of at least `bytes` (from the pool when one of that size is kept, else operator new).
void* log_block_acquire(std::size_t bytes);
// Gives a block back: kept for the next run (blocks of at least kLogPoolMinBlock bytes, while the
// pool holds at most kLogPoolBytes), else freed.
void log_block_release(void* p, std::size_t bytes) noexcept;
// What the pool keeps now [bytes].
std::size_t log_pool_bytes() noexcept;
// Frees every kept block; the bytes freed.
std::size_t log_pool_release() noexcept;

constexpr std::size_t kLogPoolMinBlock = std::size_t(1) << 12;  // a page: smaller blocks are malloc's
constexpr std::size_t kLogPoolBytes = std::size_t(1) << 26;     // 64 MiB

template <class T>
struct LogAllocator {
  using value_type = T;
  LogAllocator() noexcept = default;
  template <class U>
  LogAllocator(const LogAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(log_block_acquire(n * sizeof(T))); }
  void deallocate(T* p, std::size_t n) noexcept { log_block_release(p, n * sizeof(T)); }
  // resize() leaves new entries uninitialised (no zero fill of a whole log at its start): the loop
  // writes every entry of a row when it records it, and the log is cut to the rows written.
  template <class U>
  void construct(U* p) noexcept {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
  template <class U>
  bool operator==(const LogAllocator<U>&) const noexcept { return true; }
  template <class U>
  bool operator!=(const LogAllocator<U>&) const noexcept { return false; }
};

// One column of a run's log.
using LogColumn = std::vector<double, LogAllocator<double>>;

}  // namespace sf
