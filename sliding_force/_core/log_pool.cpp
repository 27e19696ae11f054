// The run logs' block pool (log_pool.hpp).
#include "log_pool.hpp"

#include <mutex>
#include <unordered_map>

namespace sf {

namespace {
struct LogPool {
  std::mutex lock;
  std::unordered_multimap<std::size_t, void*> blocks;  // by size [bytes]
  std::size_t bytes = 0;
};

LogPool& pool() {
  static LogPool* p = new LogPool();  // never destroyed: numpy may free a log's arrays at interpreter exit
  return *p;
}
}  // namespace

void* log_block_acquire(std::size_t bytes) {
  if (bytes >= kLogPoolMinBlock) {
    LogPool& P = pool();
    std::lock_guard<std::mutex> g(P.lock);
    auto it = P.blocks.find(bytes);
    if (it != P.blocks.end()) {
      void* p = it->second;
      P.blocks.erase(it);
      P.bytes -= bytes;
      return p;
    }
  }
  return ::operator new(bytes);
}

void log_block_release(void* p, std::size_t bytes) noexcept {
  if (p == nullptr) return;
  if (bytes >= kLogPoolMinBlock) {
    LogPool& P = pool();
    std::lock_guard<std::mutex> g(P.lock);
    if (P.bytes + bytes <= kLogPoolBytes) {
      try {
        P.blocks.emplace(bytes, p);
        P.bytes += bytes;
        return;
      } catch (...) {  // no room for the entry: free the block instead
      }
    }
  }
  ::operator delete(p);
}

std::size_t log_pool_release() noexcept {
  LogPool& P = pool();
  std::lock_guard<std::mutex> g(P.lock);
  for (auto& entry : P.blocks) ::operator delete(entry.second);
  P.blocks.clear();
  const std::size_t freed = P.bytes;
  P.bytes = 0;
  return freed;
}

std::size_t log_pool_bytes() noexcept {
  LogPool& P = pool();
  std::lock_guard<std::mutex> g(P.lock);
  return P.bytes;
}

}  // namespace sf
