#include "swarmpc/planning/path_planner.h"

#include <algorithm>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

namespace swarmpc {
namespace {

using Clock = std::chrono::steady_clock;

constexpr double kInfinity = std::numeric_limits<double>::infinity();
// Accuracy of SegmentClear's minimum distance [m].
constexpr double kSegmentTolerance = 1e-6;
// 1/φ: the golden-section bracket shrinks by this factor per evaluation.
constexpr double kInverseGolden = 0.6180339887498949;
// Candidates tried by the fallback for an unconnected start/goal (nearest first).
constexpr int kFallbackCandidates = 64;
// The second shortcutting pass looks this many waypoints ahead (bounds it to O(W · window)).
constexpr int kShortcutWindow = 64;
// Waypoint tightening: passes over the path, and bisection steps per waypoint move (the move
// is resolved to 1/2⁶ of its length).
constexpr int kTightenPasses = 4;
constexpr int kTightenBisections = 6;
// Corner cutting: in the first kCutPasses passes, for turns sharper than acos(kCutCosine)
// (45°), when it saves more than kMinCutGain [m]. Each cut adds one waypoint.
constexpr int kCutPasses = 2;
constexpr double kCutCosine = 0.7071067811865476;
constexpr double kMinCutGain = 0.01;
// SearchNode::link: bits 0–29 the parent cell + 1 (0: none), then two flags.
constexpr std::uint32_t kParentMask = (1u << 30) - 1;
constexpr std::uint32_t kClosed = 1u << 30;
constexpr std::uint32_t kTarget = 1u << 31;
// Largest grid: cell indices + 1 must fit in 30 bits.
constexpr long kMaxCells = 1'000'000'000;

std::string Format(const Vec3& v) {
  std::ostringstream out;
  out << "(" << v.x() << ", " << v.y() << ", " << v.z() << ")";
  return out.str();
}

// Largest float ≤ d, so that the stored distances never overstate the clearance.
float FloatDown(double d) {
  float f = static_cast<float>(d);
  if (static_cast<double>(f) > d) f = std::nextafter(f, -std::numeric_limits<float>::infinity());
  return f;
}

// Golden-section search for min_t f(t) on [0, 1], f(t) = signed distance of a + t d to
// `obstacle`, which is convex (the signed distance to a convex set is a supremum of affine
// functions). False as soon as a point closer than `clearance` is found; true once the
// Lipschitz bound min ≥ f_best − (hi − lo) |d| certifies the bracket [lo, hi] (which holds the
// minimiser), or the bracket is shorter than kSegmentTolerance along the segment.
bool SegmentClearOf(const Polytope& obstacle, const Vec3& a, const Vec3& d, double length,
                    double clearance) {
  const auto f = [&](double t) { return obstacle.SignedDistance(a + t * d); };
  const double f0 = f(0.0);
  if (f0 < clearance) return false;
  if (length == 0.0) return true;
  const double f1 = f(1.0);
  if (f1 < clearance) return false;
  if (std::min(f0, f1) - length >= clearance) return true;
  double lo = 0.0, hi = 1.0;
  double x1 = hi - kInverseGolden * (hi - lo), x2 = lo + kInverseGolden * (hi - lo);
  double g1 = f(x1);
  if (g1 < clearance) return false;
  double g2 = f(x2);
  if (g2 < clearance) return false;
  // ~ log(length / tolerance) / log(φ) iterations; the cap only guards against round-off.
  for (int iteration = 0; iteration < 200; ++iteration) {
    const double width = (hi - lo) * length;
    if (std::min(g1, g2) - width >= clearance || width <= kSegmentTolerance) return true;
    if (g1 < g2) {
      hi = x2;
      x2 = x1;
      g2 = g1;
      x1 = hi - kInverseGolden * (hi - lo);
      g1 = f(x1);
      if (g1 < clearance) return false;
    } else {
      lo = x1;
      x1 = x2;
      g1 = g2;
      x2 = lo + kInverseGolden * (hi - lo);
      g2 = f(x2);
      if (g2 < clearance) return false;
    }
  }
  return true;
}

// A* heap key, one 64-bit integer ordered like (f, goal first, cell index): the bits of f as a
// float (for f ≥ 0 they sort like the value), then 1 bit "not the goal", then the cell. A
// `goal` entry stands for the virtual goal node reached from target cell `cell`. Ties are
// broken by index, so the search is deterministic.
std::uint64_t HeapKey(double f, int cell, bool goal) {
  const std::uint32_t bits = std::bit_cast<std::uint32_t>(static_cast<float>(f));
  return (static_cast<std::uint64_t>(bits) << 32) | (goal ? 0u : 1u << 30) |
         static_cast<std::uint32_t>(cell);
}
int HeapKeyCell(std::uint64_t key) { return static_cast<int>(key & ((1u << 30) - 1)); }
bool HeapKeyIsGoal(std::uint64_t key) { return (key & (1u << 30)) == 0; }

// Per-cell search state, 8 bytes so that a relaxation touches one cache line and the scratch
// of a 256 000-cell grid is 2 MB. g in float: path costs of up to 10⁴ m are resolved to 1 mm,
// which only decides between near-equal grid paths (all of them clear).
struct SearchNode {
  float g = std::numeric_limits<float>::infinity();  // cost from the start [m]
  std::uint32_t link = 0;                            // parent + 1, and the flags
};
static_assert(sizeof(SearchNode) == 8);

// f(p) = ‖E (p − c)‖ − radius, E = diag(1, 1, 1/z_scale): 1-Lipschitz since E's entries are ≤ 1.
double KeepOutMargin(const KeepOut& k, const Vec3& p) {
  const Vec3 d = p - k.center;
  return Vec3(d.x(), d.y(), d.z() / k.z_scale).norm() - k.radius;
}

}  // namespace

bool PathPlanner::SegmentClear(const Vec3& a, const Vec3& b, double clearance,
                               const std::vector<KeepOut>& keep_outs) const {
  for (const KeepOut& k : keep_outs) {
    // In the scaled metric the ellipsoid is a ball: the segment's distance to its centre.
    const Vec3 e(1.0, 1.0, 1.0 / k.z_scale);
    const Vec3 sa = e.cwiseProduct(a - k.center), sd = e.cwiseProduct(b - a);
    const double len_sq = sd.squaredNorm();
    const double t = len_sq > 0.0 ? std::clamp(-sa.dot(sd) / len_sq, 0.0, 1.0) : 0.0;
    if (!((sa + t * sd).norm() >= k.radius)) return false;
  }
  return SegmentClear(a, b, clearance);
}

namespace {}  // namespace

bool PathPlannerOptions::IsValid(std::string* error) const {
  std::string message;
  if (!(std::isfinite(resolution) && resolution > 0.0)) {
    message = "resolution must be finite and > 0 [m], got " + std::to_string(resolution);
  } else if (!(std::isfinite(clearance) && clearance >= 0.0)) {
    message = "clearance must be finite and >= 0 [m], got " + std::to_string(clearance);
  } else if (max_cells < 1 || max_cells > kMaxCells) {
    message = "max_cells must be in [1, 1e9], got " + std::to_string(max_cells);
  }
  if (message.empty()) return true;
  if (error != nullptr) *error = "PathPlannerOptions: " + message;
  return false;
}

PathPlanner::PathPlanner(const Vec3& bounds_min, const Vec3& bounds_max,
                         std::vector<Polytope> obstacles, const PathPlannerOptions& options)
    : bounds_min_(bounds_min),
      bounds_max_(bounds_max),
      obstacles_(std::move(obstacles)),
      options_(options) {
  const Clock::time_point begin = Clock::now();
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument("PathPlanner: " + error);
  if (!bounds_min_.allFinite() || !bounds_max_.allFinite()) {
    throw std::invalid_argument("PathPlanner: bounds must be finite, got min " +
                                Format(bounds_min_) + " and max " + Format(bounds_max_));
  }
  static constexpr const char* kAxis[3] = {"x", "y", "z"};
  double total_cells = 1.0;
  for (int k = 0; k < 3; ++k) {
    const double extent = bounds_max_(k) - bounds_min_(k);
    if (extent < 0.0) {
      throw std::invalid_argument(std::string("PathPlanner: inverted bounds on ") + kAxis[k] +
                                  ": min " + Format(bounds_min_) + " exceeds max " +
                                  Format(bounds_max_));
    }
    // The small slack keeps e.g. 20 m / 0.25 m at 80 cells despite round-off.
    const double cells = std::max(1.0, std::ceil(extent / options_.resolution - 1e-9));
    total_cells *= cells;
    if (!(total_cells <= static_cast<double>(options_.max_cells))) {
      std::ostringstream message;
      message << "PathPlanner: the grid of bounds " << Format(bounds_min_) << " to "
              << Format(bounds_max_) << " at resolution " << options_.resolution
              << " m needs more than max_cells = " << options_.max_cells << " cells";
      throw std::invalid_argument(message.str());
    }
    size_[k] = static_cast<int>(cells);
    cell_size_(k) = extent / cells;
  }
  const long num_cells = static_cast<long>(size_[0]) * size_[1] * size_[2];

  for (int dz = -1; dz <= 1; ++dz) {
    for (int dy = -1; dy <= 1; ++dy) {
      for (int dx = -1; dx <= 1; ++dx) {
        if (dx == 0 && dy == 0 && dz == 0) continue;
        const Vec3 step(dx, dy, dz);
        neighbors_.push_back(
            {{dx, dy, dz},
             dx + static_cast<long>(size_[0]) * (dy + static_cast<long>(size_[1]) * dz),
             step.cwiseProduct(cell_size_).norm()});
      }
    }
  }

  // Only cells whose centre is closer than `influence` to an obstacle can block a node or an
  // edge: with d₁ ≥ influence = clearance + diagonal and d₂ ≥ clearance, (d₁ + d₂ − L)/2 ≥
  // clearance for every edge length L ≤ diagonal. The others keep +∞.
  const double diagonal = cell_size_.norm();
  const double influence = options_.clearance + diagonal;
  distance_.assign(static_cast<std::size_t>(num_cells), std::numeric_limits<float>::infinity());
  for (const Polytope& obstacle : obstacles_) {
    Vec3 lower = obstacle.vertices().front(), upper = lower;
    for (const Vec3& v : obstacle.vertices()) {
      lower = lower.cwiseMin(v);
      upper = upper.cwiseMax(v);
    }
    const double sphere = obstacle.bounding_radius() + influence;
    lower =
        (lower - Vec3::Constant(influence)).cwiseMax(obstacle.center() - Vec3::Constant(sphere));
    upper =
        (upper + Vec3::Constant(influence)).cwiseMin(obstacle.center() + Vec3::Constant(sphere));
    std::array<int, 3> first{}, last{};
    bool empty = false;
    for (int k = 0; k < 3; ++k) {
      if (cell_size_(k) == 0.0) {
        first[k] = last[k] = 0;
        empty = empty || bounds_min_(k) < lower(k) || bounds_min_(k) > upper(k);
        continue;
      }
      // Centre i is at min + (i + ½) h; one extra cell on each side against round-off.
      const double lo = std::floor((lower(k) - bounds_min_(k)) / cell_size_(k) - 0.5) - 1.0;
      const double hi = std::ceil((upper(k) - bounds_min_(k)) / cell_size_(k) - 0.5) + 1.0;
      first[k] = static_cast<int>(std::clamp(lo, 0.0, size_[k] - 1.0));
      last[k] = static_cast<int>(std::clamp(hi, 0.0, size_[k] - 1.0));
      empty = empty || hi < 0.0 || lo > size_[k] - 1.0;
    }
    if (empty) continue;
    const double sphere_sq = sphere * sphere;
    for (int z = first[2]; z <= last[2]; ++z) {
      for (int y = first[1]; y <= last[1]; ++y) {
        for (int x = first[0]; x <= last[0]; ++x) {
          const Vec3 p = CellCenter(x, y, z);
          if ((p - obstacle.center()).squaredNorm() > sphere_sq) continue;
          float& stored = distance_[static_cast<std::size_t>(
              x + static_cast<long>(size_[0]) * (y + static_cast<long>(size_[1]) * z))];
          stored = std::min(stored, FloatDown(obstacle.SignedDistance(p)));
        }
      }
    }
  }
  num_free_cells_ = std::count_if(distance_.begin(), distance_.end(), [&](float d) {
    return static_cast<double>(d) >= options_.clearance;
  });
  build_seconds_ = std::chrono::duration<double>(Clock::now() - begin).count();
}

Vec3 PathPlanner::CellCenter(int x, int y, int z) const {
  return bounds_min_ + (Vec3(x, y, z) + Vec3::Constant(0.5)).cwiseProduct(cell_size_);
}

Vec3 PathPlanner::CellCenter(int cell) const {
  const int x = cell % size_[0];
  const int yz = cell / size_[0];
  return CellCenter(x, yz % size_[1], yz / size_[1]);
}

int PathPlanner::CellOf(const Vec3& p) const {
  std::array<int, 3> index{};
  for (int k = 0; k < 3; ++k) {
    const double clamped = std::clamp(p(k), bounds_min_(k), bounds_max_(k));
    const double i =
        cell_size_(k) > 0.0 ? std::floor((clamped - bounds_min_(k)) / cell_size_(k)) : 0.0;
    index[k] = static_cast<int>(std::clamp(i, 0.0, size_[k] - 1.0));
  }
  return index[0] + size_[0] * (index[1] + size_[1] * index[2]);
}

bool PathPlanner::IsCellFree(const Vec3& p) const {
  if (!p.allFinite()) return false;
  return static_cast<double>(distance_[static_cast<std::size_t>(CellOf(p))]) >= options_.clearance;
}

std::vector<int> PathPlanner::ConnectedCells(const Vec3& p,
                                             const std::vector<KeepOut>& keep_outs) const {
  std::vector<int> cells;
  const int center = CellOf(p);
  const int cx = center % size_[0], cy = (center / size_[0]) % size_[1],
            cz = center / size_[0] / size_[1];
  for (int z = std::max(0, cz - 1); z <= std::min(size_[2] - 1, cz + 1); ++z) {
    for (int y = std::max(0, cy - 1); y <= std::min(size_[1] - 1, cy + 1); ++y) {
      for (int x = std::max(0, cx - 1); x <= std::min(size_[0] - 1, cx + 1); ++x) {
        const int cell = x + size_[0] * (y + size_[1] * z);
        if (static_cast<double>(distance_[static_cast<std::size_t>(cell)]) < options_.clearance) {
          continue;
        }
        if (SegmentClear(p, CellCenter(x, y, z), options_.clearance, keep_outs)) {
          cells.push_back(cell);
        }
      }
    }
  }
  return cells;
}

int PathPlanner::NearestFreeCell(const Vec3& p) const {
  // O(N) scan, then the nearest few by (distance, index): only for a blocked start or goal.
  std::vector<std::pair<double, int>> candidates;
  const int num_cells = static_cast<int>(distance_.size());
  for (int cell = 0; cell < num_cells; ++cell) {
    if (static_cast<double>(distance_[static_cast<std::size_t>(cell)]) >= options_.clearance) {
      candidates.emplace_back((CellCenter(cell) - p).squaredNorm(), cell);
    }
  }
  if (candidates.empty()) return -1;
  const std::size_t keep =
      std::min(candidates.size(), static_cast<std::size_t>(kFallbackCandidates));
  std::partial_sort(candidates.begin(), candidates.begin() + static_cast<std::ptrdiff_t>(keep),
                    candidates.end());
  for (std::size_t i = 0; i < keep; ++i) {
    if (SegmentClear(p, CellCenter(candidates[i].second), 0.0)) return candidates[i].second;
  }
  return candidates.front().second;
}

std::optional<std::vector<Vec3>> PathPlanner::Plan(const Vec3& start, const Vec3& goal) const {
  return Plan(start, goal, nullptr);
}

std::optional<std::vector<Vec3>> PathPlanner::Plan(const Vec3& start, const Vec3& goal,
                                                   PathPlanStatistics* statistics) const {
  return Plan(start, goal, {}, 0, statistics);
}

std::optional<std::vector<Vec3>> PathPlanner::Plan(const Vec3& start, const Vec3& goal,
                                                   const std::vector<KeepOut>& keep_outs,
                                                   long max_expanded_cells,
                                                   PathPlanStatistics* statistics) const {
  const Clock::time_point begin = Clock::now();
  PathPlanStatistics stats;
  const auto finish = [&](std::optional<std::vector<Vec3>> path) {
    stats.total_seconds = std::chrono::duration<double>(Clock::now() - begin).count();
    if (statistics != nullptr) *statistics = stats;
    return path;
  };
  if (!start.allFinite() || !goal.allFinite()) return finish(std::nullopt);
  const double clearance = options_.clearance;
  if (start == goal || SegmentClear(start, goal, clearance, keep_outs)) {
    stats.straight = stats.start_connected = stats.goal_connected = true;
    return finish(std::vector<Vec3>{start, goal});
  }

  std::vector<int> sources = ConnectedCells(start, keep_outs);
  std::vector<int> targets = ConnectedCells(goal, keep_outs);
  stats.start_connected = !sources.empty();
  stats.goal_connected = !targets.empty();
  if (!keep_outs.empty() && (sources.empty() || targets.empty())) return finish(std::nullopt);
  if (sources.empty()) {
    const int cell = NearestFreeCell(start);
    if (cell < 0) return finish(std::nullopt);
    sources.push_back(cell);
  }
  if (targets.empty()) {
    const int cell = NearestFreeCell(goal);
    if (cell < 0) return finish(std::nullopt);
    targets.push_back(cell);
  }

  // A* from the virtual start node (joined to each source by its segment) to the virtual goal
  // node (joined to each target). Heuristic h(c) = |centre(c) − goal|: admissible and
  // consistent for Euclidean edge costs, so the first time the goal pops its cost is optimal
  // and every cell is expanded at most once (lazy deletion of stale heap entries).
  const Clock::time_point search_begin = Clock::now();
  std::vector<SearchNode> nodes(distance_.size());
  // Binary min-heap with lazy deletion: stale entries of closed cells are skipped when popped.
  std::vector<std::uint64_t> heap;
  heap.reserve(1 << 14);
  const auto push = [&](double f, int cell, bool goal) {
    heap.push_back(HeapKey(f, cell, goal));
    std::push_heap(heap.begin(), heap.end(), std::greater<>{});
  };
  for (const int cell : targets) nodes[static_cast<std::size_t>(cell)].link |= kTarget;
  for (const int cell : sources) {
    const Vec3 center = CellCenter(cell);
    SearchNode& node = nodes[static_cast<std::size_t>(cell)];
    node.g = static_cast<float>((center - start).norm());
    push(node.g + (center - goal).norm(), cell, false);
  }
  const double two_clearance = 2.0 * clearance;
  // Keep-out margins f_k of the expanded cell; an edge of length L is kept only when
  // f_k(c₁) + f_k(c₂) ≥ L for every k (the certified rule again: f_k is 1-Lipschitz).
  std::vector<double> keep_margin(keep_outs.size());
  const auto keep_edge = [&](const Vec3& next_center, double length) {
    for (std::size_t k = 0; k < keep_outs.size(); ++k) {
      if (keep_margin[k] + KeepOutMargin(keep_outs[k], next_center) < length) return false;
    }
    return true;
  };
  int reached = -1;
  while (!heap.empty()) {
    if (max_expanded_cells > 0 && stats.expanded_cells >= max_expanded_cells) {
      stats.budget_exhausted = true;
      break;
    }
    std::pop_heap(heap.begin(), heap.end(), std::greater<>{});
    const std::uint64_t key = heap.back();
    heap.pop_back();
    const int cell = HeapKeyCell(key);
    if (HeapKeyIsGoal(key)) {
      reached = cell;
      break;
    }
    SearchNode& node = nodes[static_cast<std::size_t>(cell)];
    if (node.link & kClosed) continue;
    node.link |= kClosed;
    ++stats.expanded_cells;
    const int x = cell % size_[0];
    const int y = (cell / size_[0]) % size_[1];
    const int z = cell / size_[0] / size_[1];
    const Vec3 center = CellCenter(x, y, z);
    if (node.link & kTarget) push(node.g + (center - goal).norm(), cell, true);
    const double d = static_cast<double>(distance_[static_cast<std::size_t>(cell)]);
    for (std::size_t k = 0; k < keep_outs.size(); ++k) {
      keep_margin[k] = KeepOutMargin(keep_outs[k], center);
    }
    for (const Neighbor& neighbor : neighbors_) {
      const int nx = x + neighbor.step[0], ny = y + neighbor.step[1], nz = z + neighbor.step[2];
      if (nx < 0 || ny < 0 || nz < 0 || nx >= size_[0] || ny >= size_[1] || nz >= size_[2]) {
        continue;
      }
      const int next = static_cast<int>(cell + neighbor.offset);
      SearchNode& next_node = nodes[static_cast<std::size_t>(next)];
      if (next_node.link & kClosed) continue;
      const double d_next = static_cast<double>(distance_[static_cast<std::size_t>(next)]);
      // The certified edge rule (see the class comment); d ≥ clearance holds for `cell`.
      if (d_next < clearance || d + d_next < two_clearance + neighbor.length) continue;
      const float g = static_cast<float>(node.g + neighbor.length);
      if (g < next_node.g) {
        const Vec3 next_center = CellCenter(nx, ny, nz);
        if (!keep_outs.empty() && !keep_edge(next_center, neighbor.length)) continue;
        next_node.g = g;
        next_node.link = (next_node.link & ~kParentMask) | static_cast<std::uint32_t>(cell + 1);
        push(g + (next_center - goal).norm(), next, false);
      }
    }
  }
  stats.search_seconds = std::chrono::duration<double>(Clock::now() - search_begin).count();
  if (reached < 0) return finish(std::nullopt);

  std::vector<int> cells;
  for (int cell = reached; cell >= 0;
       cell = static_cast<int>(nodes[static_cast<std::size_t>(cell)].link & kParentMask) - 1) {
    cells.push_back(cell);
  }
  std::reverse(cells.begin(), cells.end());
  stats.grid_path_cells = static_cast<int>(cells.size());
  // Keep the turning cells only: a straight run of certified edges is one clear segment.
  std::vector<Vec3> waypoints{start};
  for (std::size_t i = 0; i < cells.size(); ++i) {
    if (i > 0 && i + 1 < cells.size() && cells[i] - cells[i - 1] == cells[i + 1] - cells[i]) {
      continue;
    }
    waypoints.push_back(CellCenter(cells[i]));
  }
  waypoints.push_back(goal);
  return finish(Shortcut(waypoints, keep_outs));
}

std::vector<Vec3> PathPlanner::Shortcut(const std::vector<Vec3>& waypoints,
                                        const std::vector<KeepOut>& keep_outs) const {
  const double clearance = options_.clearance;
  const int n = static_cast<int>(waypoints.size());
  // Pass 1, string pulling: from each anchor go as far along the path as stays visible.
  // O(W) segment tests. Segments of the input path are kept even when they fail the test (only
  // the unconnected first/last ones can).
  std::vector<Vec3> pulled{waypoints.front()};
  for (int i = 0; i < n - 1;) {
    int j = i + 1;
    while (j < n - 1 &&
           SegmentClear(waypoints[static_cast<std::size_t>(i)],
                        waypoints[static_cast<std::size_t>(j + 1)], clearance, keep_outs)) {
      ++j;
    }
    pulled.push_back(waypoints[static_cast<std::size_t>(j)]);
    i = j;
  }
  // Pass 2: visibility is not monotone along the path, so look for the furthest visible point
  // within a window, scanning back from its end. O(W · kShortcutWindow) segment tests.
  const int m = static_cast<int>(pulled.size());
  std::vector<Vec3> path{pulled.front()};
  for (int i = 0; i < m - 1;) {
    int j = i + 1;
    for (int k = std::min(m - 1, i + kShortcutWindow); k >= i + 2; --k) {
      if (SegmentClear(pulled[static_cast<std::size_t>(i)], pulled[static_cast<std::size_t>(k)],
                       clearance, keep_outs)) {
        j = k;
        break;
      }
    }
    // Drop interior waypoints that repeat their predecessor (start on a cell centre).
    if (j == m - 1 || pulled[static_cast<std::size_t>(j)] != path.back()) {
      path.push_back(pulled[static_cast<std::size_t>(j)]);
    }
    i = j;
  }
  Tighten(&path, keep_outs);
  return path;
}

void PathPlanner::Tighten(std::vector<Vec3>* path, const std::vector<KeepOut>& keep_outs) const {
  // Corners of the shortcut path are cell centres, up to a cell further from the obstacles
  // than needed. Each pass slides every interior waypoint w_i toward the closest point p of the
  // chord [w_{i−1}, w_{i+1}]; |w_{i−1} − w| + |w − w_{i+1}| is convex along w_i → p with its
  // minimum at p, so every accepted move shortens the path. The step is the largest of
  // 0, 1/2, 3/4, … (bisection) whose two segments pass SegmentClear and that stays in the
  // bounds; a waypoint whose chord is clear is dropped.
  // O(kTightenPasses · W · kTightenBisections) segment tests.
  const double clearance = options_.clearance;
  std::vector<Vec3>& w = *path;
  const auto in_bounds = [&](const Vec3& p) {
    return (p.array() >= bounds_min_.array()).all() && (p.array() <= bounds_max_.array()).all();
  };
  for (int pass = 0; pass < kTightenPasses; ++pass) {
    bool moved = false;
    for (std::size_t i = 1; i + 1 < w.size();) {
      const Vec3& before = w[i - 1];
      const Vec3& after = w[i + 1];
      if (SegmentClear(before, after, clearance, keep_outs)) {
        w.erase(w.begin() + static_cast<std::ptrdiff_t>(i));
        moved = true;
        continue;
      }
      const Vec3 chord = after - before;
      const double chord_sq = chord.squaredNorm();
      const double t =
          chord_sq > 0.0 ? std::clamp((w[i] - before).dot(chord) / chord_sq, 0.0, 1.0) : 0.0;
      const Vec3 step = before + t * chord - w[i];
      double lo = 0.0, hi = 1.0;
      for (int k = 0; k < kTightenBisections; ++k) {
        const double mid = 0.5 * (lo + hi);
        const Vec3 candidate = w[i] + mid * step;
        if (in_bounds(candidate) && SegmentClear(before, candidate, clearance, keep_outs) &&
            SegmentClear(candidate, after, clearance, keep_outs)) {
          lo = mid;
        } else {
          hi = mid;
        }
      }
      if (lo > 0.0) {
        w[i] += lo * step;
        moved = true;
      }
      // Corner cutting in the first passes, for sharp turns: replace w_i by w_i + s (w_{i−1} −
      // w_i) and w_i + s (w_{i+1} − w_i) with the largest s ≤ ½ found by bisection for which
      // the cut segment is clear (the rest lies on the old, clear segments). Shorter by the
      // triangle inequality; the tightening then pulls the two new corners out.
      const Vec3 in = before - w[i], out = after - w[i];
      const double in_norm = in.norm(), out_norm = out.norm();
      if (pass < kCutPasses && in_norm > 0.0 && out_norm > 0.0 &&
          in.dot(out) > -kCutCosine * in_norm * out_norm) {
        double cut_lo = 0.0, cut_hi = 0.5;
        for (int k = 0; k < kTightenBisections; ++k) {
          const double mid = 0.5 * (cut_lo + cut_hi);
          const Vec3 first = w[i] + mid * in, second = w[i] + mid * out;
          if (in_bounds(first) && in_bounds(second) &&
              SegmentClear(first, second, clearance, keep_outs)) {
            cut_lo = mid;
          } else {
            cut_hi = mid;
          }
        }
        if (cut_lo * (in_norm + out_norm - (out - in).norm()) > kMinCutGain) {
          const Vec3 corner = w[i];
          w[i] = corner + cut_lo * in;
          w.insert(w.begin() + static_cast<std::ptrdiff_t>(i) + 1, corner + cut_lo * out);
          moved = true;
          ++i;
        }
      }
      ++i;
    }
    if (!moved) break;
  }
}

bool PathPlanner::SegmentClear(const Vec3& a, const Vec3& b, double clearance) const {
  if (!a.allFinite() || !b.allFinite() || !std::isfinite(clearance)) return false;
  const Vec3 d = b - a;
  const double length_sq = d.squaredNorm();
  const double length = std::sqrt(length_sq);
  for (const Polytope& obstacle : obstacles_) {
    // dist(segment, P) ≥ dist(segment, sphere centre) − radius.
    const Vec3& c = obstacle.center();
    const double t = length_sq > 0.0 ? std::clamp((c - a).dot(d) / length_sq, 0.0, 1.0) : 0.0;
    if ((a + t * d - c).norm() - obstacle.bounding_radius() >= clearance) continue;
    if (!SegmentClearOf(obstacle, a, d, length, clearance)) return false;
  }
  return true;
}

int PathPlanner::FurthestVisible(const std::vector<Vec3>& path, const Vec3& position, int from,
                                 double clearance) const {
  const int size = static_cast<int>(path.size());
  if (size == 0) return -1;
  from = std::clamp(from, 0, size - 1);
  for (int i = size - 1; i >= from; --i) {
    if (SegmentClear(position, path[static_cast<std::size_t>(i)], clearance)) return i;
  }
  return from;
}

}  // namespace swarmpc
