#include "swarmpc/geometry/neighbor_index.h"

#include <algorithm>
#include <nanoflann.hpp>
#include <utility>

namespace swarmpc {

namespace {

/// nanoflann's dataset interface over a vector of points.
struct PointCloud {
  const std::vector<Vec3>* points = nullptr;
  size_t kdtree_get_point_count() const { return points->size(); }
  double kdtree_get_pt(size_t i, size_t dim) const { return (*points)[i][static_cast<int>(dim)]; }
  template <class Box>
  bool kdtree_get_bbox(Box& /*box*/) const {
    return false;  // let nanoflann compute it
  }
};

using KdTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<double, PointCloud>,
                                                   PointCloud, 3, size_t>;

}  // namespace

struct NeighborIndex::Tree {
  PointCloud cloud;
  KdTree index;
  explicit Tree(const std::vector<Vec3>* points)
      : cloud{points}, index(3, cloud, nanoflann::KDTreeSingleIndexAdaptorParams(8)) {}
};

NeighborIndex::NeighborIndex() = default;
NeighborIndex::~NeighborIndex() = default;

void NeighborIndex::Build(const std::vector<Vec3>& points) {
  points_ = points;
  tree_ = std::make_unique<Tree>(&points_);
}

int NeighborIndex::size() const { return static_cast<int>(points_.size()); }

void NeighborIndex::Nearest(const Vec3& query, int k, double radius, int exclude,
                            std::vector<int>* out) const {
  out->clear();
  if (!tree_ || points_.empty() || k <= 0) return;
  // One more than asked for, in case `exclude` is among the nearest. Ties at the cut-off
  // distance are settled by the tree, deterministically for the same points.
  const size_t want = std::min(points_.size(), static_cast<size_t>(k) + 1);
  thread_local std::vector<size_t> indices;
  thread_local std::vector<double> dist_sq;
  indices.resize(want);
  dist_sq.resize(want);
  nanoflann::KNNResultSet<double, size_t, size_t> result(want);
  result.init(indices.data(), dist_sq.data());
  tree_->index.findNeighbors(result, query.data(), nanoflann::SearchParams());
  const size_t found = result.size();
  // (distance², index) pairs sorted lexicographically: nearest first, ties by index.
  thread_local std::vector<std::pair<double, size_t>> hits;
  hits.clear();
  const double r_sq = radius * radius;
  for (size_t n = 0; n < found; ++n) {
    if (static_cast<int>(indices[n]) == exclude || dist_sq[n] > r_sq) continue;
    hits.emplace_back(dist_sq[n], indices[n]);
  }
  std::sort(hits.begin(), hits.end());
  for (const auto& [d, i] : hits) {
    if (static_cast<int>(out->size()) == k) break;
    out->push_back(static_cast<int>(i));
  }
}

}  // namespace swarmpc
