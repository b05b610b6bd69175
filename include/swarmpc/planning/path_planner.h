// Coarse global path planning through the free space around convex polytope obstacles: an
// occupancy grid with a certified edge rule, 26-connected A*, then line-of-sight shortcutting.
// Used by the per-drone MPC as a waypoint guide so that drones do not get stuck in front of a
// wall with a window or inside a concave pocket of boxes.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "swarmpc/common/types.h"
#include "swarmpc/geometry/polytope.h"

namespace swarmpc {

/// Settings of `PathPlanner`, validated once by the constructor.
struct PathPlannerOptions {
  /// Grid cell edge [m], finite and > 0. Each axis gets ⌈extent / resolution⌉ cells (at least
  /// one), stretched to cover the bounds exactly, so the actual cell edge is ≤ resolution.
  /// Halving it lets the planner find gaps ~2 × resolution narrower, at 8× the cells.
  double resolution = 0.25;
  /// Distance kept from every obstacle [m], finite and ≥ 0 (body radius + margin). The flight
  /// volume's bounds are not obstacles: no clearance is kept from them.
  double clearance = 0.5;
  /// Largest grid [cells], in [1, 10⁹]: the constructor throws std::invalid_argument for a
  /// larger one. Memory is 4 B per cell for the grid and 8 B per cell (plus the heap) during
  /// a `Plan`.
  long max_cells = 4'000'000;

  /// True when every field is in range; otherwise false and a message naming the field in
  /// `error` (when not null).
  bool IsValid(std::string* error) const;
};

/// A region a path must also stay out of, beside the obstacles: the open ellipsoid
/// {p : (p_x − c_x)² + (p_y − c_y)² + ((p_z − c_z) / z_scale)² < radius²} (a drone that stands
/// still, with its downwash). radius ≥ 0, z_scale ≥ 1.
struct KeepOut {
  Vec3 center = Vec3::Zero();  ///< [m]
  double radius = 0.0;         ///< [m]
  double z_scale = 1.0;
};

/// How one `PathPlanner::Plan` call went (for logs and benchmarks).
struct PathPlanStatistics {
  bool straight = false;          ///< the straight segment start–goal was clear: no search
  bool start_connected = false;   ///< the first segment was checked clear (see `Plan`)
  bool goal_connected = false;    ///< the last segment was checked clear (see `Plan`)
  int expanded_cells = 0;         ///< A* expansions [cells]
  int grid_path_cells = 0;        ///< cells on the A* path before shortcutting
  bool budget_exhausted = false;  ///< the search stopped at `max_expanded_cells`
  double search_seconds = 0.0;    ///< A* time, scratch initialisation included [s]
  double total_seconds = 0.0;     ///< whole `Plan` call [s]
};

/// A coarse planner over a static world, in the world frame [m].
///
/// Grid: the box [bounds_min, bounds_max] is cut into cells; each cell stores d, the exact
/// signed distance from its centre to the nearest obstacle (only cells within an obstacle's
/// bounding box and bounding sphere grown by clearance + one cell diagonal are computed; all
/// others are far enough to count as d = ∞).
///
/// Cell-free rule (conservative, certified): a cell is a node when d ≥ clearance, and two
/// neighbouring nodes are joined by an edge of length L (cell centre to centre) only when
/// (d₁ + d₂ − L) / 2 ≥ clearance. Since the distance to the obstacles is 1-Lipschitz, every
/// point of the edge is then ≥ clearance from every obstacle, so every grid path is clear without
/// any segment test. Cost of being certified: an aperture (a hole through a wall) wider than
/// 2 × clearance + 2 × cell is always passable on the grid, a narrower one down to 2 × clearance
/// + 1 cell only for a favourable grid alignment (the defaults pass a 1.5 m window exactly at
/// the limit; halve the resolution for tighter gaps).
///
/// Plan: 26-connected A* with the Euclidean heuristic (admissible and consistent, so the grid
/// path is the shortest on the graph up to float rounding of the costs, ~1e-7 relative), ties
/// broken by cell index; then line-of-sight shortcutting with the exact `SegmentClear` test (a
/// merge is made only when the merged segment is clear) and a tightening that slides the
/// corners off the cell centres and cuts sharp corners, each move checked by `SegmentClear`
/// (the path gets within ~1 % of the shortest clear path in the tests; corners then lie up to
/// 1e-6 m inside the clearance).
///
/// Complexity: construction O(N + Σ_k N_k m_k) with N the cells, N_k the cells near obstacle k
/// (its bounding box ∩ bounding sphere grown by clearance + one cell diagonal) and m_k its
/// half-spaces. A `Plan` is O(N) to initialise its scratch plus O(E log E) for the search
/// (E ≤ 26 × expanded cells heap entries), plus O(W) `SegmentClear` calls for W turning points of
/// the grid path (O(64 W) at worst for the second shortcutting pass, O(50 W) for tightening).
/// `SegmentClear` is O(K · m · log(L / 1e-6 m)) for the K obstacles whose bounding sphere comes
/// within `clearance` of the segment (of length L).
///
/// Immutable after construction; `Plan` and the queries are const and thread-safe (scratch is
/// local to each call), so many drones may plan at once.
class PathPlanner {
 public:
  /// Builds the grid. Throws std::invalid_argument with a message for invalid `options`,
  /// non-finite bounds, bounds_max < bounds_min on an axis (equal bounds give a single layer of
  /// cells), or a grid of more than `options.max_cells` cells. Obstacles outside the bounds are
  /// allowed (they still count in `SegmentClear`).
  PathPlanner(const Vec3& bounds_min, const Vec3& bounds_max, std::vector<Polytope> obstacles,
              const PathPlannerOptions& options = {});

  /// Waypoints [start, w_1, …, goal] [m] of a collision-free path; start and goal are included as
  /// given (also when outside the bounds). Returns {start, goal} when start = goal or when the
  /// straight segment is clear (always the case without obstacles); nullopt when start or goal
  /// is not finite, or when no path exists on the grid (e.g. start enclosed).
  ///
  /// Start and goal may lie anywhere: the search begins at the free cells of the 3 × 3 × 3 block
  /// around the cell of the start clamped into the bounds that the start sees (`SegmentClear`),
  /// and ends likewise at the goal. When no such cell exists (start within clearance of an
  /// obstacle, i.e. in a blocked cell, or hemmed in), the search starts from the nearest free
  /// cell, preferring among the 64 nearest the first whose segment from the start does not enter
  /// an obstacle; that first segment is then not checked (`statistics->start_connected` is
  /// false); the same holds for the goal and the last segment. Every other segment of the
  /// returned path passes `SegmentClear` with `options.clearance`, and the interior waypoints lie
  /// inside the bounds.
  std::optional<std::vector<Vec3>> Plan(const Vec3& start, const Vec3& goal) const;
  /// As above, and fills `statistics` (when not null).
  std::optional<std::vector<Vec3>> Plan(const Vec3& start, const Vec3& goal,
                                        PathPlanStatistics* statistics) const;
  /// As above, and the path also keeps out of every `keep_outs` ellipsoid (its nodes, edges and
  /// shortcut segments; start and goal must see a free cell outside them, else nullopt: no
  /// fallback anchor). The search stops with nullopt after `max_expanded_cells` expansions
  /// (> 0; 0 is unbounded), so that its time is bounded. Each edge test is O(keep_outs).
  std::optional<std::vector<Vec3>> Plan(const Vec3& start, const Vec3& goal,
                                        const std::vector<KeepOut>& keep_outs,
                                        long max_expanded_cells,
                                        PathPlanStatistics* statistics) const;

  /// True when every point of segment [a, b] [m] is at least `clearance` [m] from every obstacle,
  /// exact up to 1e-6 m (true may be returned when the minimum distance is within 1e-6 m below
  /// `clearance`). The signed distance to a convex set is convex along a segment, so per obstacle
  /// its minimum is bracketed by golden-section search, stopping as soon as an evaluated point is
  /// closer than `clearance` (false) or the Lipschitz bound certifies the bracket (true).
  /// Obstacles whose bounding sphere stays `clearance` away from the segment are skipped. a = b
  /// tests one point. False for non-finite arguments.
  bool SegmentClear(const Vec3& a, const Vec3& b, double clearance) const;

  /// For a drone at `position` [m] following `path`: the largest index i with from ≤ i < size
  /// such that SegmentClear(position, path[i], clearance), scanning from the end; `from` when no
  /// such waypoint is visible. `from` is clamped into [0, size − 1]; −1 for an empty path.
  /// O(size − from) `SegmentClear` calls.
  int FurthestVisible(const std::vector<Vec3>& path, const Vec3& position, int from,
                      double clearance) const;

  /// True when segment [a, b] stays out of every keep-out (exact: the segment's distance to the
  /// centre in the scaled metric is ≥ radius) and SegmentClear(a, b, clearance).
  bool SegmentClear(const Vec3& a, const Vec3& b, double clearance,
                    const std::vector<KeepOut>& keep_outs) const;

  /// True when the planner was given at least one obstacle.
  bool has_obstacles() const { return !obstacles_.empty(); }
  /// The obstacles, in the order given.
  const std::vector<Polytope>& obstacles() const { return obstacles_; }
  const PathPlannerOptions& options() const { return options_; }
  const Vec3& bounds_min() const { return bounds_min_; }
  const Vec3& bounds_max() const { return bounds_max_; }
  /// Cells along x, y, z.
  const std::array<int, 3>& grid_size() const { return size_; }
  /// Actual cell edges along x, y, z [m] (≤ resolution; 0 on an axis with equal bounds).
  const Vec3& cell_size() const { return cell_size_; }
  /// Cells whose centre is at least `clearance` from every obstacle (the graph's nodes).
  long num_free_cells() const { return num_free_cells_; }
  /// Wall-clock time the constructor spent building the grid [s].
  double build_seconds() const { return build_seconds_; }
  /// True when the cell containing `p` (clamped into the bounds) is a node of the graph.
  bool IsCellFree(const Vec3& p) const;

 private:
  struct Neighbor {
    std::array<int, 3> step;  // −1, 0 or +1 per axis
    long offset;              // index difference [cells]
    double length;            // centre-to-centre distance [m]
  };

  int CellOf(const Vec3& p) const;
  Vec3 CellCenter(int x, int y, int z) const;
  Vec3 CellCenter(int cell) const;
  // Free cells of the 3×3×3 block around p's cell visible from p; empty when none.
  std::vector<int> ConnectedCells(const Vec3& p, const std::vector<KeepOut>& keep_outs) const;
  // The fallback anchor for an unconnected start/goal; −1 when no cell is free.
  int NearestFreeCell(const Vec3& p) const;
  std::vector<Vec3> Shortcut(const std::vector<Vec3>& waypoints,
                             const std::vector<KeepOut>& keep_outs) const;
  // Slides interior waypoints toward their neighbours' chord while the path stays clear.
  void Tighten(std::vector<Vec3>* path, const std::vector<KeepOut>& keep_outs) const;

  Vec3 bounds_min_, bounds_max_;
  std::vector<Polytope> obstacles_;
  PathPlannerOptions options_;
  std::array<int, 3> size_{1, 1, 1};
  Vec3 cell_size_ = Vec3::Zero();
  // Per cell (x fastest, then y, then z): the signed distance from its centre to the nearest
  // obstacle, rounded down to float [m]; +∞ when at least clearance + one cell diagonal.
  std::vector<float> distance_;
  std::vector<Neighbor> neighbors_;
  long num_free_cells_ = 0;
  double build_seconds_ = 0.0;
};

}  // namespace swarmpc
