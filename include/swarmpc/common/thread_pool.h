// The worker threads on which per-drone controllers and Monte Carlo trials run in parallel.
#pragma once

#include <functional>
#include <memory>

namespace swarmpc {

/// A fixed set of worker threads (a oneTBB task arena). `ForEach(n, fn)` calls fn(0) … fn(n − 1)
/// once each, spread over the threads, and returns when all are done. The calls must be
/// independent (each writes only its own drone's data); then the results do not depend on the
/// thread count or on scheduling.
class ThreadPool {
 public:
  /// `threads` ≥ 1 workers, or 0 for one per core. The calling thread takes part.
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return threads_; }
  /// Runs fn(i) for i in [0, n). With one thread, in order on the calling thread. `fn` must
  /// not throw.
  void ForEach(int n, const std::function<void(int)>& fn);

 private:
  struct Arena;
  int threads_ = 1;
  std::unique_ptr<Arena> arena_;
};

}  // namespace swarmpc
