// Nearest-neighbour queries over the drones' positions: what each drone can sense.
#pragma once

#include <memory>
#include <vector>

#include "swarmpc/common/types.h"

namespace swarmpc {

/// A k-d tree (nanoflann) over a set of points, rebuilt every control step. Queries are const
/// and may run concurrently from many threads. Build: O(N log N); a query: O(log N + k)
/// expected for points spread in space (not an O(N) scan).
class NeighborIndex {
 public:
  NeighborIndex();
  ~NeighborIndex();
  NeighborIndex(const NeighborIndex&) = delete;
  NeighborIndex& operator=(const NeighborIndex&) = delete;

  /// Indexes a copy of `points` (all finite).
  void Build(const std::vector<Vec3>& points);
  int size() const;

  /// The indices of at most `k` points within distance `radius` [m] of `query`, nearest first
  /// (ties by smaller index), skipping index `exclude` (−1: none). `out` is overwritten; it
  /// allocates only when it must grow.
  void Nearest(const Vec3& query, int k, double radius, int exclude, std::vector<int>* out) const;

 private:
  struct Tree;
  std::vector<Vec3> points_;
  std::unique_ptr<Tree> tree_;
};

}  // namespace swarmpc
