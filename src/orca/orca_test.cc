#include "swarmpc/orca/orca.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <limits>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace swarmpc {
namespace {

const std::string kDataDir = SWARMPC_SOURCE_DIR "/tests/data/orca3d";

// The reference ran in single precision (ε = 2⁻²⁴ ≈ 6e-8) on inputs printed with 7 significant
// digits (a second relative rounding of ≤ 5e-8). Where the plane is well conditioned that gives
// errors of 1e-7..1e-5 relative (largest on overlapping pairs, where u = (R/dt − |w|) n
// cancels); 2e-4 leaves a margin of ten over the worst seen. Where it is not (see
// `ReferenceErrorEstimate`), the tolerance grows with the estimated error of the reference.
constexpr double kReferenceTolerance = 2e-4;
constexpr double kFloatEpsilon = 0x1p-24;
// Above this estimated error the reference plane is rounding noise and is not compared.
constexpr double kReferenceNoise = 1e-2;

double ScaledError(double actual, double expected) {
  return std::abs(actual - expected) / std::max(1.0, std::abs(expected));
}

// First-order estimate of the rounding error of RVO2-3D's single-precision plane, relative to
// max(1, |x|), for A's plane wrt B (spheres, d = p_B − p_A, v = v_A − v_B). The normal is ŵ, so
// an error δw of w costs δw/|w| in the normal and |u| δw/|w| + δ|u| in the point; w is a
// difference of terms of size |v| and |d|·t (t = 1/tau, the cone's t, or 1/dt). On the cone
// side RVO2 computes t from the discriminant b² − a c, which cancels (b² ≈ a c) when v is
// nearly parallel to d: its error ε(b² + |a c|) becomes ε(b² + |a c|)/(2a√disc) in t. Near
// head-on pairs (v within ~1e-6 rad of the line of centres) make |w| tiny and the estimate
// ≫ 1: the reference normal is then noise (or NaN when w rounds to 0).
double ReferenceErrorEstimate(const Vec3& d, const Vec3& v, double radius, double tau, double dt,
                              OrcaRegion region) {
  const double eps = kFloatEpsilon;
  const double dist_sq = d.squaredNorm();
  const double dist = std::sqrt(dist_sq);
  double t;  // Scale of the d term in w [1/s].
  double dt_error = 0.0;
  if (region == OrcaRegion::kCutoffSphere) {
    t = 1.0 / tau;
  } else if (region == OrcaRegion::kCollision) {
    t = 1.0 / dt;
  } else {
    const double gap = dist_sq - radius * radius;
    const double cross_sq = d.cross(v).squaredNorm();
    const double b = d.dot(v);
    const double c = v.squaredNorm() - cross_sq / gap;
    const double sqrt_disc = std::sqrt(cross_sq * radius * radius / gap);
    t = (b + sqrt_disc) / dist_sq;
    dt_error = eps * (b * b + std::abs(dist_sq * c)) / (2.0 * dist_sq * sqrt_disc);
  }
  const Vec3 w = v - t * d;
  const double w_error = eps * (v.norm() + t * dist) + dist * dt_error;
  const double normal_error = w_error / w.norm();
  const double u_norm = std::abs(radius * t - w.norm());
  const double u_error = eps * (radius * t + w.norm()) + radius * dt_error + w_error;
  return std::max(normal_error, u_norm * normal_error + u_error);
}

// A CSV table of numbers with a header; "nan" parses as NaN.
class CsvTable {
 public:
  explicit CsvTable(const std::string& path) {
    std::ifstream in(path);
    if (!in) {
      ADD_FAILURE() << "cannot open " << path;
      return;
    }
    std::string line;
    std::getline(in, line);
    int index = 0;
    for (const std::string& name : Split(line)) column_[name] = index++;
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      std::vector<double> row;
      for (const std::string& cell : Split(line)) row.push_back(std::strtod(cell.c_str(), nullptr));
      EXPECT_EQ(static_cast<int>(row.size()), index) << path << ": " << line;
      rows_.push_back(std::move(row));
    }
  }
  int size() const { return static_cast<int>(rows_.size()); }
  double Get(int row, const std::string& name) const {
    const auto it = column_.find(name);
    EXPECT_NE(it, column_.end()) << "no column " << name;
    return it == column_.end() ? std::nan("") : rows_[row][it->second];
  }
  Vec3 GetVec(int row, const std::string& x, const std::string& y, const std::string& z) const {
    return Vec3(Get(row, x), Get(row, y), Get(row, z));
  }

 private:
  static std::vector<std::string> Split(const std::string& line) {
    std::vector<std::string> cells;
    std::stringstream stream(line);
    std::string cell;
    while (std::getline(stream, cell, ',')) cells.push_back(cell);
    return cells;
  }
  std::map<std::string, int> column_;
  std::vector<std::vector<double>> rows_;
};

Vec3 RandomUnit(std::mt19937& rng) {
  std::normal_distribution<double> normal;
  Vec3 v;
  do {
    v = Vec3(normal(rng), normal(rng), normal(rng));
  } while (v.norm() < 1e-3);
  return v.normalized();
}

Vec3 RandomInBall(std::mt19937& rng, double radius) {
  std::uniform_real_distribution<double> uniform(-1.0, 1.0);
  Vec3 v;
  do {
    v = Vec3(uniform(rng), uniform(rng), uniform(rng));
  } while (v.squaredNorm() > 1.0);
  return radius * v;
}

bool AllFinite(const OrcaPlaneResult& r) {
  return r.plane.point.allFinite() && r.plane.normal.allFinite() && r.u.allFinite();
}

// ---- ORCA planes against RVO2-3D -----------------------------------------------------------

// Every row: rows where the estimated error of the reference is small to 2e-4 (1692 rows), rows
// where it is larger to 2e-4 + 10× the estimate (6 rows, near head-on or with the cone's
// discriminant cancelling in float), and rows where the reference is rounding noise (estimate
// > 1e-2, in fact > 1e3: cone side with v_rel within ~1e-6 rad of the line of centres, 302 rows,
// 126 of them NaN) only for finiteness. The test checks that the noise rows are such, and that
// they include every NaN row.
TEST(OrcaPlaneTest, MatchesReferencePairPlanes) {
  const CsvTable table(kDataDir + "/pair_planes.csv");
  ASSERT_EQ(table.size(), 2000);
  std::map<OrcaRegion, int> regions;
  int loosened = 0;
  int noise = 0;
  int reference_nan = 0;
  double worst = 0.0;
  double worst_loosened = 0.0;
  double worst_ratio = 0.0;  // error / estimate, rows with estimate ≥ 1e-6
  for (int i = 0; i < table.size(); ++i) {
    const Vec3 pa = table.GetVec(i, "pax", "pay", "paz");
    const Vec3 va = table.GetVec(i, "vax", "vay", "vaz");
    const Vec3 pb = table.GetVec(i, "pbx", "pby", "pbz");
    const Vec3 vb = table.GetVec(i, "vbx", "vby", "vbz");
    const double tau = table.Get(i, "tau");
    const double dt = table.Get(i, "dt");
    const OrcaPairShape shape{table.Get(i, "ra") + table.Get(i, "rb"), 1.0};
    const OrcaPlaneResult result = ComputeOrcaPlane(pb - pa, va, vb, shape, tau, dt);
    ASSERT_TRUE(AllFinite(result)) << "row " << i;
    ++regions[result.region];
    const Vec3 point = table.GetVec(i, "point_x", "point_y", "point_z");
    const Vec3 normal = table.GetVec(i, "normal_x", "normal_y", "normal_z");
    const double estimate =
        ReferenceErrorEstimate(pb - pa, va - vb, shape.combined_radius, tau, dt, result.region);
    const bool has_nan = !point.allFinite() || !normal.allFinite();
    reference_nan += has_nan ? 1 : 0;
    if (has_nan || !(estimate < kReferenceNoise)) {
      EXPECT_FALSE(estimate < kReferenceNoise)
          << "row " << i << ": NaN reference, estimate " << estimate;
      const double sine = (pb - pa).cross(va - vb).norm() / ((pb - pa).norm() * (va - vb).norm());
      EXPECT_LT(sine, 1e-5) << "row " << i << ": noisy reference but not head-on";
      EXPECT_EQ(result.region, OrcaRegion::kConeSide) << "row " << i;
      ++noise;
      continue;
    }
    double error = 0.0;
    for (int k = 0; k < 3; ++k) {
      error = std::max({error, ScaledError(result.plane.point[k], point[k]),
                        ScaledError(result.plane.normal[k], normal[k])});
    }
    EXPECT_LE(error, kReferenceTolerance + 10.0 * estimate)
        << "row " << i << ", estimated reference error " << estimate;
    if (estimate >= 1e-6) worst_ratio = std::max(worst_ratio, error / estimate);
    if (kReferenceTolerance + 10.0 * estimate > 2.0 * kReferenceTolerance) {
      ++loosened;
      worst_loosened = std::max(worst_loosened, error);
    } else {
      worst = std::max(worst, error);
    }
  }
  std::cout << "pair_planes: cutoff " << regions[OrcaRegion::kCutoffSphere] << ", cone "
            << regions[OrcaRegion::kConeSide] << ", collision " << regions[OrcaRegion::kCollision]
            << "; worst scaled error " << worst << " (" << 2000 - loosened - noise
            << " rows at 2e-4), " << worst_loosened << " (" << loosened
            << " rows ill-conditioned in float), worst error/estimate " << worst_ratio << "; "
            << noise << " near head-on rows with a noise reference (" << reference_nan << " NaN)\n";
  EXPECT_GT(regions[OrcaRegion::kCutoffSphere], 0);
  EXPECT_GT(regions[OrcaRegion::kConeSide], 0);
  EXPECT_GT(regions[OrcaRegion::kCollision], 0);
  EXPECT_LE(loosened, 10);
  EXPECT_LE(noise, 320);  // 302: of the 500 near head-on rows (every fourth).
}

// ---- The velocity LP against RVO2-3D -------------------------------------------------------

TEST(OrcaVelocityTest, MatchesReferenceVelocities) {
  const CsvTable table(kDataDir + "/lp_velocities.csv");
  ASSERT_GT(table.size(), 0);
  int cases = 0;
  int infeasible = 0;
  double worst_feasible = 0.0;
  double worst_infeasible = 0.0;
  double worst_error = 0.0;
  double worst_case = -1.0;
  double worst_case_estimate = 0.0;
  std::vector<OrcaPlane> planes;
  for (int begin = 0; begin < table.size();) {
    const double case_id = table.Get(begin, "case");
    int end = begin;
    while (end < table.size() && table.Get(end, "case") == case_id) ++end;
    ASSERT_EQ(table.Get(begin, "agent"), 0.0) << "case " << case_id;
    ASSERT_EQ(end - begin - 1, static_cast<int>(table.Get(begin, "k"))) << "case " << case_id;
    const double tau = table.Get(begin, "tau");
    const double dt = table.Get(begin, "dt");
    const double max_speed = table.Get(begin, "max_speed");
    const OrcaPairShape shape{2.0 * table.Get(begin, "radius"), 1.0};
    const Vec3 p0 = table.GetVec(begin, "px", "py", "pz");
    const Vec3 v0 = table.GetVec(begin, "vx", "vy", "vz");
    planes.clear();
    std::vector<double> estimates;
    for (int j = begin + 1; j < end; ++j) {
      const Vec3 d = table.GetVec(j, "px", "py", "pz") - p0;
      const Vec3 vj = table.GetVec(j, "vx", "vy", "vz");
      const OrcaPlaneResult r = ComputeOrcaPlane(d, v0, vj, shape, tau, dt);
      planes.push_back(r.plane);
      estimates.push_back(
          ReferenceErrorEstimate(d, v0 - vj, shape.combined_radius, tau, dt, r.region));
    }
    const OrcaVelocityResult result =
        SolveOrcaVelocity(planes, table.GetVec(begin, "pref_x", "pref_y", "pref_z"), max_speed);
    const Vec3 expected = table.GetVec(begin, "new_vx", "new_vy", "new_vz");
    // The reference's error is that of its planes that are active at the solution.
    double active_estimate = 0.0;
    for (std::size_t j = 0; j < planes.size(); ++j) {
      const double slack = planes[j].normal.dot(result.velocity - planes[j].point);
      if (std::abs(slack - (result.feasible ? 0.0 : -result.max_violation)) <= 1e-9) {
        active_estimate = std::max(active_estimate, estimates[j]);
      }
    }
    double error = 0.0;
    for (int k = 0; k < 3; ++k) {
      error = std::max(error, ScaledError(result.velocity[k], expected[k]));
    }
    ASSERT_LT(active_estimate, kReferenceNoise) << "case " << case_id;
    EXPECT_LE(error, kReferenceTolerance + 10.0 * active_estimate)
        << "case " << case_id << (result.feasible ? " (feasible)" : " (infeasible)") << ": got "
        << result.velocity.transpose() << ", expected " << expected.transpose()
        << ", estimated reference error " << active_estimate;
    if (error > worst_error) {
      worst_error = error;
      worst_case = case_id;
      worst_case_estimate = active_estimate;
    }
    double& worst = result.feasible ? worst_feasible : worst_infeasible;
    worst = std::max(worst, error);
    infeasible += result.feasible ? 0 : 1;
    ++cases;
    begin = end;
  }
  std::cout << "lp_velocities: " << cases << " cases, " << infeasible
            << " infeasible; worst scaled error feasible " << worst_feasible << ", infeasible "
            << worst_infeasible << " (largest in case " << worst_case
            << ", whose active planes have an estimated reference error of " << worst_case_estimate
            << ")\n";
  EXPECT_EQ(cases, 600);
  EXPECT_GT(infeasible, 0);
}

// ---- Ellipsoids ----------------------------------------------------------------------------

TEST(OrcaEllipsoidTest, UnitZScaleIsTheSphere) {
  std::mt19937 rng(1);
  for (int i = 0; i < 200; ++i) {
    const Vec3 d = RandomInBall(rng, 3.0);
    const Vec3 va = RandomInBall(rng, 2.0);
    const Vec3 vb = RandomInBall(rng, 2.0);
    const OrcaPlaneResult sphere = ComputeOrcaPlane(d, va, vb, {0.6}, 2.0, 0.1);
    const OrcaPlaneResult unit = ComputeOrcaPlane(d, va, vb, {0.6, 1.0}, 2.0, 0.1);
    EXPECT_EQ(unit.plane.point, sphere.plane.point);
    EXPECT_EQ(unit.plane.normal, sphere.plane.normal);
    EXPECT_EQ(unit.u, sphere.u);
    EXPECT_EQ(unit.region, sphere.region);
    // The ellipsoid path is continuous at z_scale = 1.
    const OrcaPlaneResult near = ComputeOrcaPlane(d, va, vb, {0.6, 1.0 + 1e-9}, 2.0, 0.1);
    if (near.region == sphere.region) {
      EXPECT_LE((near.plane.point - sphere.plane.point).norm(), 1e-6);
      EXPECT_LE((near.plane.normal - sphere.plane.normal).norm(), 1e-6);
    }
  }
}

TEST(OrcaEllipsoidTest, VerticalPairInsideEllipsoidCollides) {
  // R = 0.6, z_scale = 2: vertically 1.5 R = 0.9 apart is outside the sphere, inside the
  // ellipsoid (semi-axis 1.2). At rest, scaled d' = 0.45 ẑ, w' = −d'/dt: u' = −(R − 0.45)/dt ẑ
  // = −1.5 ẑ, u = 2 u' = −3 ẑ; normal −ẑ; point = ½u = −1.5 ẑ.
  const double radius = 0.6;
  const double dt = 0.1;
  const Vec3 d(0.0, 0.0, 1.5 * radius);
  const OrcaPlaneResult sphere =
      ComputeOrcaPlane(d, Vec3::Zero(), Vec3::Zero(), {radius, 1.0}, 2.0, dt);
  EXPECT_NE(sphere.region, OrcaRegion::kCollision);
  const OrcaPlaneResult ellipsoid =
      ComputeOrcaPlane(d, Vec3::Zero(), Vec3::Zero(), {radius, 2.0}, 2.0, dt);
  EXPECT_EQ(ellipsoid.region, OrcaRegion::kCollision);
  EXPECT_LE((ellipsoid.plane.normal - Vec3(0, 0, -1)).norm(), 1e-15);
  EXPECT_LE((ellipsoid.u - Vec3(0, 0, -3.0)).norm(), 1e-14);
  EXPECT_LE((ellipsoid.plane.point - Vec3(0, 0, -1.5)).norm(), 1e-14);
  // Both take half: after dt the pair is 0.9 + 0.1·3 = 1.2 = z_scale·R apart, on the ellipsoid.
  EXPECT_NEAR(d.z() - dt * ellipsoid.u.z(), 2.0 * radius, 1e-14);
}

TEST(OrcaEllipsoidTest, HorizontalPairIgnoresZScale) {
  std::mt19937 rng(2);
  const auto horizontal = [&](double scale) {
    Vec3 v = RandomInBall(rng, scale);
    v.z() = 0.0;
    return v;
  };
  for (int i = 0; i < 200; ++i) {
    const Vec3 d = horizontal(3.0);
    const Vec3 va = horizontal(2.0);
    const Vec3 vb = horizontal(2.0);
    const OrcaPlaneResult sphere = ComputeOrcaPlane(d, va, vb, {0.6, 1.0}, 2.0, 0.1);
    for (const double z_scale : {0.5, 2.0, 3.0}) {
      const OrcaPlaneResult ellipsoid = ComputeOrcaPlane(d, va, vb, {0.6, z_scale}, 2.0, 0.1);
      EXPECT_EQ(ellipsoid.region, sphere.region);
      EXPECT_LE((ellipsoid.plane.point - sphere.plane.point).norm(), 1e-15);
      EXPECT_LE((ellipsoid.plane.normal - sphere.plane.normal).norm(), 1e-15);
      EXPECT_EQ(ellipsoid.plane.normal.z(), 0.0);
    }
  }
}

// An independent check of the mapped plane, from the definition of the truncated velocity
// obstacle of the ellipsoid: VO = {v : min_{t ∈ [0, tau]} |S(d − t v)| < R}, S = diag(1, 1,
// 1/z_scale). With responsibility 1, v_A + u − v_B must lie on its boundary (g = R below), and
// the plane normal must be the outward normal there, ∇g ∝ t* S²(t* v − d) (envelope theorem at
// the minimiser t*). t* = tau on the cut-off sphere, t* < tau on the cone side. When the pair
// overlaps, the boundary is that of {v : |S(d − dt v)| < R} instead (t* = dt).
TEST(OrcaEllipsoidTest, MappedPlaneTouchesTheEllipsoidVelocityObstacle) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::map<OrcaRegion, int> regions;
  for (int i = 0; i < 3000; ++i) {
    const double radius = 0.3 + uniform(rng);
    const double z_scale = 1.0 + 2.0 * uniform(rng);
    const double tau = 0.5 + 3.0 * uniform(rng);
    const double dt = 0.1;
    const Vec3 d = RandomInBall(rng, 4.0);
    const Vec3 va = RandomInBall(rng, 2.0);
    const Vec3 vb = i % 2 == 0 ? Vec3(RandomInBall(rng, 2.0)) : Vec3(va - d / (0.5 * tau));
    const OrcaPlaneResult result = ComputeOrcaPlane(d, va, vb, {radius, z_scale}, tau, dt, 1.0);
    ++regions[result.region];
    const Vec3 s(1.0, 1.0, 1.0 / z_scale);
    const Vec3 v = result.plane.point - vb;  // The new relative velocity.
    double t_star = dt;
    if (result.region != OrcaRegion::kCollision) {
      const Vec3 sv = v.cwiseProduct(s);
      t_star = std::clamp(d.cwiseProduct(s).dot(sv) / sv.squaredNorm(), 0.0, tau);
      if (result.region == OrcaRegion::kCutoffSphere) {
        EXPECT_NEAR(t_star, tau, 1e-9 * tau) << i;
      } else {
        EXPECT_LT(t_star, tau * (1.0 + 1e-9)) << i;
      }
    } else {
      EXPECT_LE(d.cwiseProduct(s).norm(), radius) << i;
    }
    const Vec3 gap = (d - t_star * v).cwiseProduct(s);
    EXPECT_NEAR(gap.norm(), radius, 1e-9) << i;
    const Vec3 gradient = t_star * (t_star * v - d).cwiseProduct(s).cwiseProduct(s);
    EXPECT_LE((gradient.normalized() - result.plane.normal).norm(), 1e-8) << i;
    EXPECT_NEAR(result.plane.normal.norm(), 1.0, 1e-15);
    // A relative velocity already on the boundary needs no change, with the same normal.
    const OrcaPlaneResult again =
        ComputeOrcaPlane(d, result.plane.point, vb, {radius, z_scale}, tau, dt, 1.0);
    EXPECT_LE(again.u.norm(), 1e-9) << i;
    EXPECT_LE((again.plane.normal - result.plane.normal).norm(), 1e-6) << i;
  }
  EXPECT_GT(regions[OrcaRegion::kCutoffSphere], 0);
  EXPECT_GT(regions[OrcaRegion::kConeSide], 0);
  EXPECT_GT(regions[OrcaRegion::kCollision], 0);
}

// ---- Reciprocity ---------------------------------------------------------------------------

TEST(OrcaPlaneTest, ReciprocalPlanesAreOpposite) {
  std::mt19937 rng(4);
  for (int i = 0; i < 2000; ++i) {
    const double z_scale = i % 2 == 0 ? 1.0 : 2.5;
    const OrcaPairShape shape{0.6, z_scale};
    const Vec3 d = RandomInBall(rng, 3.0);
    const Vec3 va = RandomInBall(rng, 2.0);
    // Every fifth pair on the cone axis (v_rel = 2 d/tau): the degenerate branch.
    const Vec3 vb = i % 5 == 0 ? Vec3(va - 2.0 * d) : Vec3(RandomInBall(rng, 2.0));
    const OrcaPlaneResult a = ComputeOrcaPlane(d, va, vb, shape, 1.0, 0.1);
    const OrcaPlaneResult b = ComputeOrcaPlane(-d, vb, va, shape, 1.0, 0.1);
    EXPECT_EQ(a.region, b.region) << i;
    EXPECT_LE((b.plane.normal + a.plane.normal).norm(), 1e-12) << i;
    EXPECT_LE((b.u + a.u).norm(), 1e-12 * std::max(1.0, a.u.norm())) << i;
    EXPECT_LE((b.plane.point - (vb - 0.5 * a.u)).norm(), 1e-12 * std::max(1.0, a.u.norm())) << i;
  }
}

// ---- Degenerate inputs ---------------------------------------------------------------------

TEST(OrcaPlaneTest, DegenerateInputsGiveFinitePlanes) {
  const double radius = 0.6;
  const double tau = 2.0;
  const double dt = 0.1;
  const Vec3 d(1.0, 0.5, -0.2);
  const Vec3 zero = Vec3::Zero();
  const auto check = [&](const Vec3& rel_pos, const Vec3& va, const Vec3& vb, double z_scale,
                         const char* what) {
    const OrcaPlaneResult r = ComputeOrcaPlane(rel_pos, va, vb, {radius, z_scale}, tau, dt);
    EXPECT_TRUE(AllFinite(r)) << what;
    EXPECT_NEAR(r.plane.normal.norm(), 1.0, 1e-15) << what;
    return r;
  };
  for (const double z_scale : {1.0, 2.0}) {
    // Coincident at rest: normal +x, u = R/dt x̂.
    OrcaPlaneResult r = check(zero, zero, zero, z_scale, "coincident at rest");
    EXPECT_EQ(r.region, OrcaRegion::kCollision);
    EXPECT_EQ(r.plane.normal, Vec3::UnitX());
    EXPECT_NEAR(r.u.x(), radius / dt, 1e-12);
    // Coincident, moving apart along y: normal along v_rel.
    r = check(zero, Vec3(0, 1, 0), zero, z_scale, "coincident moving");
    EXPECT_LE((r.plane.normal - Vec3::UnitY()).norm(), 1e-15);
    EXPECT_NEAR(r.u.y(), radius / dt - 1.0, 1e-12);
    // Both at rest apart: cut-off sphere; A may approach B by (|d| − R)/tau (sphere case).
    r = check(d, zero, zero, z_scale, "at rest");
    EXPECT_EQ(r.region, OrcaRegion::kCutoffSphere);
    if (z_scale == 1.0) {
      EXPECT_LE((r.u - (d.norm() - radius) / tau * d.normalized()).norm(), 1e-15);
    }
    // Overlapping with v_rel = d/dt (w = 0): normal −d̂ (sphere) / −S²d normalised.
    // (Exact binary fractions so that w = v' − d'/dt vanishes exactly; 1/0.1 rounds to 10.)
    const Vec3 overlap(0.25, 0.125, 0.0625);
    r = check(overlap, 10.0 * overlap, zero, z_scale, "overlap, w = 0");
    EXPECT_EQ(r.region, OrcaRegion::kCollision);
    const Vec3 expected = -overlap.cwiseProduct(Vec3(1, 1, 1 / (z_scale * z_scale)));
    EXPECT_LE((r.plane.normal - expected.normalized()).norm(), 1e-15);
  }
  // Exactly tangent: counts as overlap.
  OrcaPlaneResult r = check(Vec3(radius, 0, 0), Vec3(0.3, 0, 0), zero, 1.0, "tangent");
  EXPECT_EQ(r.region, OrcaRegion::kCollision);
  // Nearly tangent (|d|² − R² at round-off level), approaching along the tangent and head on.
  for (const double excess : {1e-16, 1e-13, 1e-10}) {
    const Vec3 near_tangent((1.0 + excess) * radius, 0.0, 0.0);
    r = check(near_tangent, Vec3(0.2, 1.0, 0.0), zero, 1.0, "nearly tangent, sideways");
    r = check(near_tangent, Vec3(1.0, 0.0, 0.0), zero, 1.0, "nearly tangent, head on");
  }
  // v_rel on the cone axis (beyond the cut-off) and at the cut-off centre (tie, cone side): the
  // fallback is the limit of the generic formula from the AnyPerpendicular(d) side.
  for (const double speed : {2.0 / tau, 1.0 / tau}) {
    r = check(d, speed * d, zero, 1.0, "on axis");
    EXPECT_EQ(r.region, OrcaRegion::kConeSide);
    const Vec3 off_axis = speed * d + 1e-7 * AnyPerpendicular(d);
    const OrcaPlaneResult nearby = ComputeOrcaPlane(d, off_axis, zero, {radius}, tau, dt);
    EXPECT_EQ(nearby.region, OrcaRegion::kConeSide);
    EXPECT_LE((nearby.plane.normal - r.plane.normal).norm(), 1e-6);
    EXPECT_LE((nearby.u - r.u).norm(), 1e-6);
    EXPECT_NEAR(r.u.norm(), radius * speed, 1e-12);  // Distance t·R from the axis point t·d.
  }
  // Zero radius and vertical axes (AnyPerpendicular's second branch).
  check(d, zero, zero, 1.0, "");
  EXPECT_TRUE(AllFinite(ComputeOrcaPlane(Vec3(0, 0, 2), Vec3(0, 0, 3), zero, {0.0}, tau, dt)));
  EXPECT_TRUE(AllFinite(ComputeOrcaPlane(Vec3(0, 0, 2), Vec3(0, 0, 3), zero, {0.6}, tau, dt)));
  EXPECT_NEAR(AnyPerpendicular(Vec3(0, 0, 2)).dot(Vec3::UnitZ()), 0.0, 1e-15);
  EXPECT_EQ(AnyPerpendicular(zero), Vec3::UnitX());
}

// ---- The velocity LP: optimality -----------------------------------------------------------

double MaxViolation(const std::vector<OrcaPlane>& planes, const Vec3& v) {
  double worst = -std::numeric_limits<double>::infinity();
  for (const OrcaPlane& p : planes) worst = std::max(worst, p.normal.dot(p.point - v));
  return worst;
}

TEST(OrcaVelocityTest, NoPlanesClipsPreferredToBall) {
  OrcaVelocityResult r = SolveOrcaVelocity({}, Vec3(3, 4, 0), 2.0);
  EXPECT_TRUE(r.feasible);
  EXPECT_LE((r.velocity - Vec3(1.2, 1.6, 0)).norm(), 1e-15);
  r = SolveOrcaVelocity({}, Vec3(0.3, 0.4, 0), 2.0);
  EXPECT_EQ(r.velocity, Vec3(0.3, 0.4, 0));
}

TEST(OrcaVelocityTest, ParallelAndDuplicatePlanes) {
  const OrcaPlane up{Vec3(0, 0, 0.5), Vec3::UnitZ()};
  // Duplicates: the projection onto v_z ≥ 0.5.
  OrcaVelocityResult r = SolveOrcaVelocity({up, up, up}, Vec3(1, 0, 0), 2.0);
  EXPECT_TRUE(r.feasible);
  EXPECT_LE((r.velocity - Vec3(1, 0, 0.5)).norm(), 1e-15);
  // Opposite parallel planes 1 apart: infeasible, least violation 0.5 on the mid plane v_z = 0
  // (the tie along it is broken towards the last plane's direction, within the ball).
  const OrcaPlane down{Vec3(0, 0, -0.5), -Vec3::UnitZ()};
  r = SolveOrcaVelocity({up, down}, Vec3(1, 0, 0), 2.0);
  EXPECT_FALSE(r.feasible);
  EXPECT_NEAR(r.max_violation, 0.5, 1e-15);
  EXPECT_NEAR(r.velocity.z(), 0.0, 1e-15);
  EXPECT_LE(r.velocity.norm(), 2.0 * (1.0 + 1e-15));
  // A plane outside the ball: infeasible, the ball point nearest to it.
  r = SolveOrcaVelocity({OrcaPlane{Vec3(3, 0, 0), Vec3::UnitX()}}, Vec3::Zero(), 2.0);
  EXPECT_FALSE(r.feasible);
  EXPECT_LE((r.velocity - Vec3(2, 0, 0)).norm(), 1e-15);
  EXPECT_NEAR(r.max_violation, 1.0, 1e-15);
}

// Feasible instances (built around a known feasible point): the result is feasible, and it is
// the projection of `preferred` onto the feasible set C: (preferred − v)·(y − v) ≤ 0 for every
// y ∈ C (the variational inequality characterising the projection onto a convex set), checked
// on random y near v and across the ball.
TEST(OrcaVelocityTest, FeasibleResultIsTheProjection) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<OrcaPlane> planes;
  int checked_points = 0;
  for (int instance = 0; instance < 300; ++instance) {
    const double max_speed = 1.0 + 2.0 * uniform(rng);
    const Vec3 inside = RandomInBall(rng, 0.7 * max_speed);
    planes.clear();
    const int m = 1 + instance % 12;
    for (int k = 0; k < m; ++k) {
      const Vec3 n = RandomUnit(rng);
      planes.push_back({inside - 0.3 * max_speed * uniform(rng) * n, n});
    }
    const Vec3 preferred = RandomInBall(rng, 2.0 * max_speed);
    const OrcaVelocityResult r = SolveOrcaVelocity(planes, preferred, max_speed);
    ASSERT_TRUE(r.feasible) << instance;
    const Vec3 v = r.velocity;
    EXPECT_LE(r.max_violation, 1e-12) << instance;
    EXPECT_NEAR(r.max_violation, MaxViolation(planes, v), 1e-15);
    EXPECT_LE(v.norm(), max_speed * (1.0 + 1e-12)) << instance;
    for (int s = 0; s < 4000; ++s) {
      const double scale = s < 1000 ? 1e-3 : s < 2000 ? 1e-1 : 2.0;
      const Vec3 y = s < 2000 ? Vec3(v + scale * max_speed * RandomInBall(rng, 1.0))
                              : Vec3(RandomInBall(rng, max_speed));
      if (y.norm() > max_speed || MaxViolation(planes, y) > 0.0) continue;
      ++checked_points;
      EXPECT_LE((preferred - v).dot(y - v), 1e-10 * (y - v).norm()) << instance;
    }
  }
  EXPECT_GT(checked_points, 100000);
}

// The least largest violation over the ball |v| ≤ r, exactly, by enumerating the candidate
// optima of the LP min δ s.t. n_k·(p_k − v) ≤ δ, |v| ≤ r: generically the optimum has either
// four planes active with equal violation (a 4×4 linear system), or the ball active with one
// plane (v = r n_i), two (the farthest point along n_i of the disc where the ball meets the
// plane of equal violation), or three (the two points where the line of equal violation meets
// the sphere). Each candidate is a point of the ball, so the smallest largest violation among
// them is the minimum. O(m⁴); `argmin` gets the candidate.
double ExactMinMaxViolation(const std::vector<OrcaPlane>& planes, double r, Vec3* argmin) {
  const int m = static_cast<int>(planes.size());
  double best = std::numeric_limits<double>::infinity();
  const auto consider = [&](const Vec3& v) {
    if (!v.allFinite() || v.norm() > r * (1.0 + 1e-12)) return;
    const double value = MaxViolation(planes, v);
    if (value < best) best = value, *argmin = v;
  };
  // Equal violation of planes i and j: (n_i − n_j)·v = n_i·p_i − n_j·p_j.
  const auto bisector = [&](int i, int j, Vec3* normal, double* offset) {
    *normal = planes[i].normal - planes[j].normal;
    *offset = planes[i].normal.dot(planes[i].point) - planes[j].normal.dot(planes[j].point);
    return normal->norm() > 1e-9;
  };
  for (int i = 0; i < m; ++i) {
    const Vec3& ni = planes[i].normal;
    consider(r * ni);
    for (int j = 0; j < m; ++j) {
      Vec3 a;
      double c;
      if (j == i || !bisector(i, j, &a, &c)) continue;
      const double a_norm = a.norm();
      const Vec3 center = (c / a_norm) * (a / a_norm);
      const double disc_sq = r * r - center.squaredNorm();
      const Vec3 along = ni - ni.dot(a / a_norm) * (a / a_norm);
      if (disc_sq >= 0.0 && along.norm() > 1e-12) {
        consider(center + std::sqrt(disc_sq) * along.normalized());
      }
      for (int k = j + 1; k < m; ++k) {
        Vec3 b;
        double e;
        if (k == i || !bisector(i, k, &b, &e)) continue;
        Eigen::Matrix<double, 2, 3> rows;
        rows << a.transpose(), b.transpose();
        const Eigen::Matrix2d gram = rows * rows.transpose();
        if (std::abs(gram.determinant()) < 1e-12) continue;
        const Vec3 base = rows.transpose() * gram.inverse() * Eigen::Vector2d(c, e);
        const Vec3 direction = a.cross(b).normalized();
        const double half_chord_sq = r * r - base.squaredNorm();
        if (half_chord_sq < 0.0) continue;
        consider(base + std::sqrt(half_chord_sq) * direction);
        consider(base - std::sqrt(half_chord_sq) * direction);
        if (j < i) continue;  // Four planes: each set once (i < j < k < l).
        for (int l = k + 1; l < m; ++l) {
          if (l == i) continue;
          Eigen::Matrix4d system;
          Eigen::Vector4d rhs;
          int row = 0;
          for (const int q : {i, j, k, l}) {
            system.row(row) << planes[q].normal.transpose(), 1.0;
            rhs(row++) = planes[q].normal.dot(planes[q].point);
          }
          if (std::abs(system.determinant()) < 1e-12) continue;
          consider(system.partialPivLu().solve(rhs).head<3>());
        }
      }
    }
  }
  return best;
}

TEST(OrcaVelocityTest, InfeasibleResultMinimisesTheLargestViolation) {
  std::mt19937 rng(6);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::vector<OrcaPlane> planes;
  std::vector<OrcaPlane> scratch;
  int infeasible = 0;
  double worst_value = 0.0;
  double worst_argmin = 0.0;
  for (int instance = 0; instance < 400; ++instance) {
    const double max_speed = 1.0 + 2.0 * uniform(rng);
    planes.clear();
    const int m = 2 + instance % 11;
    for (int k = 0; k < m; ++k) {
      const Vec3 n = RandomUnit(rng);
      planes.push_back({(0.2 + 1.0 * uniform(rng)) * max_speed * n + RandomInBall(rng, 0.3), n});
    }
    const OrcaVelocityResult r =
        SolveOrcaVelocity(planes, RandomInBall(rng, max_speed), max_speed, &scratch);
    Vec3 argmin = Vec3::Zero();
    const double exact = ExactMinMaxViolation(planes, max_speed, &argmin);
    EXPECT_LE(r.velocity.norm(), max_speed * (1.0 + 1e-12)) << instance;
    EXPECT_NEAR(r.max_violation, MaxViolation(planes, r.velocity), 1e-15);
    if (r.feasible) {
      EXPECT_LE(exact, 1e-12) << instance;  // The set was not empty.
      continue;
    }
    ++infeasible;
    EXPECT_GT(exact, 0.0) << instance;
    EXPECT_GT(r.max_violation, 0.0) << instance;
    EXPECT_NEAR(r.max_violation, exact, 1e-12 * max_speed) << instance;
    // The minimiser is unique for planes in general position.
    EXPECT_LE((r.velocity - argmin).norm(), 1e-8 * max_speed) << instance;
    worst_value = std::max(worst_value, std::abs(r.max_violation - exact));
    worst_argmin = std::max(worst_argmin, (r.velocity - argmin).norm());
    // And no random point of the ball does better.
    for (int s = 0; s < 2000; ++s) {
      EXPECT_GE(MaxViolation(planes, RandomInBall(rng, max_speed)), r.max_violation - 1e-12);
    }
  }
  std::cout << "infeasible LPs: " << infeasible << " of 400; vs exact enumeration: worst |Δ"
            << "violation| " << worst_value << " m/s, worst |Δv| " << worst_argmin << " m/s\n";
  EXPECT_GT(infeasible, 100);
}

}  // namespace
}  // namespace swarmpc
