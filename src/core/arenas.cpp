// The pool behind ArenaLease (core/arenas.hpp).
#include "core/arenas.hpp"

#include <algorithm>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

namespace saddle {
namespace {

struct Pool {
  std::mutex mutex;
  std::map<int, std::vector<std::unique_ptr<tbb::task_arena>>> idle;  // by worker count
};

// Never destroyed: a lease may be given back from a thread that outlives main() (a Python
// thread at interpreter exit), and TBB's own globals may already be gone when static
// destructors run; the arenas stay reachable through this pointer, so leak checkers do not
// count them.
Pool& pool() {
  static Pool* p = new Pool;
  return *p;
}

}  // namespace

ArenaLease::ArenaLease(int workers) : workers_(std::max(workers, 1)), arena_(nullptr) {
  Pool& p = pool();
  {
    std::lock_guard lock(p.mutex);
    auto& idle = p.idle[workers_];
    if (!idle.empty()) {
      arena_ = idle.back().release();
      idle.pop_back();
    }
  }
  if (!arena_) arena_ = new tbb::task_arena(workers_);
}

ArenaLease::~ArenaLease() {
  std::unique_ptr<tbb::task_arena> arena(arena_);
  Pool& p = pool();
  std::lock_guard lock(p.mutex);
  // push_back may throw std::bad_alloc: the arena is then destroyed instead of kept.
  try {
    p.idle[workers_].push_back(std::move(arena));
  } catch (...) {
  }
}

}  // namespace saddle
