// Nearest-neighbour queries over the drones' positions: what each drone can sense.
#pragma once

#include <vector>

#include "swarmpc/common/types.h"

namespace swarmpc {

/// A k-d tree over a set of points, rebuilt every control step. Queries are const and may run
/// concurrently from many threads. Build: O(N log N); a query: O(log N + k) expected for points
/// spread in space (not an O(N) scan). A build of at most as many points as an earlier one
/// reuses that build's storage: it allocates nothing.
class NeighborIndex {
 public:
  /// Indexes a copy of `points` (all finite).
  void Build(const std::vector<Vec3>& points);
  int size() const { return static_cast<int>(items_.size()); }

  /// The indices of at most `k` points within distance `radius` [m] of `query`, nearest first
  /// (ties by smaller index), skipping index `exclude` (−1: none). Distances are compared as
  /// dx² + dy² + dz² summed in that order, exactly. `out` is overwritten; it allocates only
  /// when it must grow (and a thread's first query allocates its scratch).
  void Nearest(const Vec3& query, int k, double radius, int exclude, std::vector<int>* out) const;

 private:
  /// A point and its index in the built set, stored in tree order.
  struct Item {
    Vec3 p;
    int index;
  };
  /// A subtree over items [begin, end). A leaf has `dim` −1; an inner node's left child is the
  /// next node, its right child `right`, split on coordinate `dim`: every left point has
  /// p[dim] ≤ left_max, every right point p[dim] ≥ right_min.
  struct Node {
    double left_max, right_min;
    int begin, end;
    int dim, right;
  };
  struct Search;

  int BuildNode(int begin, int end);

  std::vector<Item> items_;
  std::vector<Node> nodes_;                       // pre-order, the root first
  Vec3 min_ = Vec3::Zero(), max_ = Vec3::Zero();  // the points' bounding box
};

}  // namespace swarmpc
