#include "swarmpc/geometry/neighbor_index.h"

#include <algorithm>
#include <cmath>
#include <limits>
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

/// A nanoflann result set that keeps the `capacity` smallest (distance², index) pairs in
/// lexicographic order, so that ties at the cut-off go to the smaller indices. nanoflann's
/// KNNResultSet keeps whichever tied point the traversal meets first, and the tree only offers
/// a point whose distance is strictly below worstDist(): once full, worstDist() is the next
/// double above the current worst, so that tied points are still offered.
class FirstByDistanceThenIndex {
 public:
  FirstByDistanceThenIndex(size_t capacity, std::vector<std::pair<double, size_t>>* hits)
      : capacity_(capacity), hits_(hits) {
    hits_->clear();
    hits_->reserve(capacity + 1);
  }
  size_t size() const { return hits_->size(); }
  bool full() const { return hits_->size() == capacity_; }
  bool addPoint(double dist, size_t index) {
    const std::pair<double, size_t> hit(dist, index);
    if (full() && !(hit < hits_->back())) return true;
    hits_->insert(std::upper_bound(hits_->begin(), hits_->end(), hit), hit);
    if (hits_->size() > capacity_) hits_->pop_back();
    return true;  // go on searching
  }
  double worstDist() const {
    return full() ? std::nextafter(hits_->back().first, std::numeric_limits<double>::infinity())
                  : std::numeric_limits<double>::max();
  }

 private:
  size_t capacity_;
  std::vector<std::pair<double, size_t>>* hits_;
};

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
  // One more than asked for, in case `exclude` is among the nearest.
  const size_t want = std::min(points_.size(), static_cast<size_t>(k) + 1);
  thread_local std::vector<std::pair<double, size_t>> hits;
  FirstByDistanceThenIndex result(want, &hits);
  tree_->index.findNeighbors(result, query.data(), nanoflann::SearchParams());
  const double r_sq = radius * radius;
  for (const auto& [d, i] : hits) {
    if (static_cast<int>(out->size()) == k || d > r_sq) break;
    if (static_cast<int>(i) != exclude) out->push_back(static_cast<int>(i));
  }
}

}  // namespace swarmpc
