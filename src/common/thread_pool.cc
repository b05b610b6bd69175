#include "swarmpc/common/thread_pool.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>

namespace swarmpc {

struct ThreadPool::Arena {
  explicit Arena(int threads) : arena(threads) {}
  tbb::task_arena arena;
};

ThreadPool::ThreadPool(int threads) {
  threads_ = threads > 0 ? threads : std::max(1, tbb::this_task_arena::max_concurrency());
  if (threads_ > 1) arena_ = std::make_unique<Arena>(threads_);
}

ThreadPool::~ThreadPool() = default;

void ThreadPool::ForEach(int n, const std::function<void(int)>& fn) {
  if (!arena_ || n <= 1) {
    for (int i = 0; i < n; ++i) fn(i);
    return;
  }
  // One drone per task: per-drone solves are long (~0.1–1 ms) and uneven, so fine-grained
  // stealing balances best.
  arena_->arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, n, 1), [&](const tbb::blocked_range<int>& r) {
      for (int i = r.begin(); i != r.end(); ++i) fn(i);
    });
  });
}

}  // namespace swarmpc
