#include "swarmpc/geometry/neighbor_index.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <utility>

namespace swarmpc {

namespace {

/// Points per leaf at most. A split node has more, so each of its halves keeps at least half
/// of this: a tree of n > kLeafSize points has at most n / (kLeafSize / 2) leaves.
constexpr int kLeafSize = 8;

/// The squared distance from coordinate `q` to the interval [lo, hi] (0 inside it).
double SquaredGap(double q, double lo, double hi) {
  if (q < lo) return (lo - q) * (lo - q);
  if (q > hi) return (q - hi) * (q - hi);
  return 0.0;
}

}  // namespace

// --- build ---------------------------------------------------------------------------------------

void NeighborIndex::Build(const std::vector<Vec3>& points) {
  const int n = static_cast<int>(points.size());
  items_.resize(points.size());
  for (int i = 0; i < n; ++i) items_[static_cast<size_t>(i)] = {points[static_cast<size_t>(i)], i};
  nodes_.clear();
  // Nodes: 2·leaves − 1. The bound grows with n, so a smaller rebuild never reallocates.
  nodes_.reserve(2 * static_cast<size_t>(std::max(1, n / (kLeafSize / 2))));
  min_ = max_ = Vec3::Zero();
  if (n == 0) return;
  min_ = max_ = points[0];
  for (const Vec3& p : points) {
    min_ = min_.cwiseMin(p);
    max_ = max_.cwiseMax(p);
  }
  BuildNode(0, n);
}

/// Splits items [begin, end) at their median along the coordinate of widest spread
/// (std::nth_element, O(m)), then builds both halves: O(N log N) for the whole tree.
int NeighborIndex::BuildNode(int begin, int end) {
  const int id = static_cast<int>(nodes_.size());
  nodes_.push_back({0.0, 0.0, begin, end, -1, -1});
  if (end - begin <= kLeafSize) return id;
  const auto first = items_.begin() + begin, last = items_.begin() + end;
  Vec3 lo = first->p, hi = first->p;
  for (auto it = first; it != last; ++it) {
    lo = lo.cwiseMin(it->p);
    hi = hi.cwiseMax(it->p);
  }
  int dim = 0;
  (hi - lo).maxCoeff(&dim);
  const int mid = begin + (end - begin) / 2;
  std::nth_element(first, items_.begin() + mid, last,
                   [dim](const Item& a, const Item& b) { return a.p[dim] < b.p[dim]; });
  double left_max = -std::numeric_limits<double>::infinity();
  for (auto it = first; it != items_.begin() + mid; ++it) left_max = std::max(left_max, it->p[dim]);
  Node& node = nodes_[static_cast<size_t>(id)];
  node.dim = dim;
  node.left_max = left_max;
  node.right_min = items_[static_cast<size_t>(mid)].p[dim];
  BuildNode(begin, mid);
  const int right = BuildNode(mid, end);
  nodes_[static_cast<size_t>(id)].right = right;
  return id;
}

// --- query ---------------------------------------------------------------------------------------

/// One query: the best `k` (distance², index) pairs so far, sorted, in `hits`.
///
/// A subtree is skipped only when a lower bound of its points' distances² is strictly above
/// the worst kept pair's distance², so that a tied point of smaller index is still found. The
/// bound is exact in floating point: per coordinate, the squared gap to a slab that holds the
/// subtree's points (rounding is monotone, so it is ≤ that coordinate's term of any point's
/// distance²), summed in the points' order x, y, z.
struct NeighborIndex::Search {
  const NeighborIndex& index;
  const Vec3& q;
  int exclude;
  size_t k;
  double r_sq;  // admit distances² ≤ r_sq
  std::vector<std::pair<double, int>>& hits;

  double Limit() const { return hits.size() == k ? hits.back().first : r_sq; }

  void Offer(double d_sq, int i) {
    if (!(d_sq <= r_sq) || i == exclude) return;
    const std::pair<double, int> hit(d_sq, i);
    if (hits.size() == k) {
      if (!(hit < hits.back())) return;
      hits.pop_back();
    }
    hits.insert(std::upper_bound(hits.begin(), hits.end(), hit), hit);
  }

  /// Visits node `id`, whose points are at distance² ≥ gap[0] + gap[1] + gap[2] per
  /// coordinate; the nearer child first.
  void Visit(int id, double* gap) {
    const Node& node = index.nodes_[static_cast<size_t>(id)];
    if (node.dim < 0) {
      for (int j = node.begin; j < node.end; ++j) {
        const Item& item = index.items_[static_cast<size_t>(j)];
        const double dx = q.x() - item.p.x(), dy = q.y() - item.p.y(), dz = q.z() - item.p.z();
        Offer(dx * dx + dy * dy + dz * dz, item.index);
      }
      return;
    }
    const double qd = q[node.dim];
    const double past_left = qd - node.left_max, before_right = node.right_min - qd;
    const bool left_first = past_left < before_right;
    Visit(left_first ? id + 1 : node.right, gap);
    // The far child's slab: p[dim] ≥ right_min or p[dim] ≤ left_max.
    const double far_gap = left_first ? before_right : past_left;
    const double saved = gap[node.dim];
    if (far_gap > 0.0) gap[node.dim] = std::max(saved, far_gap * far_gap);
    if (!(gap[0] + gap[1] + gap[2] > Limit())) Visit(left_first ? node.right : id + 1, gap);
    gap[node.dim] = saved;
  }
};

void NeighborIndex::Nearest(const Vec3& query, int k, double radius, int exclude,
                            std::vector<int>* out) const {
  out->clear();
  if (items_.empty() || k <= 0) return;
  const size_t want = std::min(items_.size(), static_cast<size_t>(k));
  thread_local std::vector<std::pair<double, int>> hits;
  hits.clear();
  hits.reserve(want);
  double r_sq = radius * radius;
  if (std::isnan(r_sq)) r_sq = std::numeric_limits<double>::infinity();
  Search search{*this, query, exclude, want, r_sq, hits};
  double gap[3];
  for (int d = 0; d < 3; ++d) gap[d] = SquaredGap(query[d], min_[d], max_[d]);
  if (!(gap[0] + gap[1] + gap[2] > search.Limit())) search.Visit(0, gap);
  for (const auto& hit : hits) out->push_back(hit.second);
}

}  // namespace swarmpc
