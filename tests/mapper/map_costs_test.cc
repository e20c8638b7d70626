// The cost functors of the survey map solve (mapper/src/map_costs.h): each
// one against numerical derivatives (ceres::GradientChecker, central
// differences), and its value at a known truth.
#include <algorithm>
#include <cmath>
#include <string>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <ceres/cost_function.h>
#include <gtest/gtest.h>

#include "magmap/navcore/frames.h"
#include "column_sources.h"
#include "field_tiles.h"
#include "map_costs.h"

namespace magmap {
namespace {

using mapper_internal::BodyFieldEpisodeCost;
using mapper_internal::BodyFieldSampleCost;
using mapper_internal::ColumnModel;
using mapper_internal::CurlFreeCost;
using mapper_internal::DenseLinearCost;
using mapper_internal::LinearCombinationCost;
using mapper_internal::NodePriorCost;
using mapper_internal::SoftIronAxisScaleCost;
using mapper_internal::SoftIronScaleCost;
using mapper_internal::TravelHeadingCost;

// Analytic and automatic Jacobians agree with central differences to this
// relative precision (the functors are smooth; differences of order h^2).
constexpr double kJacobianRelTol = 1e-6;

// The cost's Jacobians against central differences of its residuals, per
// parameter component: |J - J_num| <= tol * max(1, |J_num|) (step 1e-6 of
// max(1, |x|)). Our own check rather than ceres::GradientChecker, whose
// ProbeResults the sanitizer build cannot read across the library boundary.
bool CheckGradients(const ceres::CostFunction& cost, std::vector<std::vector<double>>* params,
                    std::string* report) {
  const std::vector<int32_t>& sizes = cost.parameter_block_sizes();
  const int n_res = cost.num_residuals();
  if (sizes.size() != params->size()) {
    *report = "parameter block count mismatch";
    return false;
  }
  std::vector<const double*> ptr;
  for (std::size_t i = 0; i < params->size(); ++i) {
    if (static_cast<int>((*params)[i].size()) != sizes[i]) {
      *report = "parameter block " + std::to_string(i) + " has the wrong size";
      return false;
    }
    ptr.push_back((*params)[i].data());
  }
  std::vector<double> r(static_cast<std::size_t>(n_res)), rp(r.size()), rm(r.size());
  std::vector<std::vector<double>> jac(params->size());
  std::vector<double*> jac_ptr;
  for (std::size_t i = 0; i < params->size(); ++i) {
    jac[i].assign(static_cast<std::size_t>(n_res * sizes[i]), 0.0);
    jac_ptr.push_back(jac[i].data());
  }
  if (!cost.Evaluate(ptr.data(), r.data(), jac_ptr.data())) {
    *report = "Evaluate failed";
    return false;
  }
  bool ok = true;
  for (std::size_t i = 0; i < params->size(); ++i) {
    for (int k = 0; k < sizes[i]; ++k) {
      double& x = (*params)[i][static_cast<std::size_t>(k)];
      const double x0 = x, h = 1e-6 * std::max(1.0, std::abs(x0));
      x = x0 + h;
      const bool okp = cost.Evaluate(ptr.data(), rp.data(), nullptr);
      x = x0 - h;
      const bool okm = cost.Evaluate(ptr.data(), rm.data(), nullptr);
      x = x0;
      if (!okp || !okm) {
        *report += "Evaluate failed at a probe\n";
        return false;
      }
      for (int j = 0; j < n_res; ++j) {
        const double num = (rp[j] - rm[j]) / (2.0 * h);
        const double ana = jac[i][static_cast<std::size_t>(j * sizes[i] + k)];
        if (std::abs(ana - num) > 10.0 * kJacobianRelTol * std::max(1.0, std::abs(num))) {
          ok = false;
          *report += "block " + std::to_string(i) + " component " + std::to_string(k) +
                     " residual " + std::to_string(j) + ": analytic " + std::to_string(ana) +
                     " numeric " + std::to_string(num) + "\n";
        }
      }
    }
  }
  return ok;
}

std::vector<double> Random(std::mt19937& rng, int n, double scale, double offset = 0.0) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> v(static_cast<std::size_t>(n));
  for (double& x : v) x = offset + scale * u(rng);
  return v;
}

TEST(MapCostsTest, BodyFieldSampleJacobiansMatchNumericalDerivatives) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 5; ++trial) {
    const double w[4] = {0.1, 0.2, 0.3, 0.4};
    const Eigen::Matrix3d M =
        Eigen::AngleAxisd(0.7 * trial + 0.2, Eigen::Vector3d(0.3, -0.5, 1.0).normalized())
            .toRotationMatrix() * 0.98;  // a window's mean rotation is slightly shorter
    const ceres::AutoDiffCostFunction<BodyFieldSampleCost, 3, 3, 3, 3, 3, 1, 1, 3, 6> cost(
        new BodyFieldSampleCost(w, 0.35, M, Eigen::Vector3d(5.0, -20.0, 30.0), 0.4));
    std::vector<std::vector<double>> params = {
        Random(rng, 3, 30.0), Random(rng, 3, 30.0), Random(rng, 3, 30.0), Random(rng, 3, 30.0),
        Random(rng, 1, 3.0),  Random(rng, 1, 3.0),  Random(rng, 3, 20.0),
        {1.02, 0.01, -0.02, 0.97, 0.015, 1.01}};
    std::string log;
    EXPECT_TRUE(CheckGradients(cost, &params, &log)) << log;
  }
}

TEST(MapCostsTest, BodyFieldSampleIsZeroAtTheTruth) {
  // Truth: a field F at all four nodes, device at azimuth 30 deg, level
  // frame yawed by theta from ENU, hard and soft iron.
  const Eigen::Vector3d F(3.0, 21.0, -43.0);
  const double theta = 0.4;
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Matrix3d R_enu_body =
      Eigen::AngleAxisd(-DegToRad(30.0), Eigen::Vector3d::UnitZ()).toRotationMatrix() *
      Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d R_lvl_body = Rz.transpose() * R_enu_body;
  Eigen::Matrix3d S;
  S << 1.03, 0.02, -0.01, 0.02, 0.97, 0.015, -0.01, 0.015, 1.01;
  const Eigen::Vector3d h(12.0, -25.0, 40.0);
  const Eigen::Vector3d m = S * (R_enu_body.transpose() * F) + h;
  const double w[4] = {0.25, 0.25, 0.25, 0.25};
  BodyFieldSampleCost cost(w, 0.5, R_lvl_body, m, 0.3);
  const double s6[6] = {S(0, 0), S(0, 1), S(0, 2), S(1, 1), S(1, 2), S(2, 2)};
  double r[3];
  ASSERT_TRUE(cost(F.data(), F.data(), F.data(), F.data(), &theta, &theta, h.data(), s6, r));
  for (double x : r) EXPECT_NEAR(x, 0.0, 1e-12);
  // A heading one degree off moves the prediction by ~|F_h| * 1 deg.
  const double off = theta + DegToRad(1.0);
  ASSERT_TRUE(cost(F.data(), F.data(), F.data(), F.data(), &off, &off, h.data(), s6, r));
  EXPECT_NEAR(std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]) * 0.3,
              std::hypot(F.x(), F.y()) * DegToRad(1.0), 0.02);
}

TEST(MapCostsTest, BodyFieldEpisodeJacobiansMatchNumericalDerivatives) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 5; ++trial) {
    const double w[4] = {0.4, 0.1, 0.3, 0.2};
    const Eigen::Matrix3d M =
        Eigen::AngleAxisd(0.9 * trial - 0.4, Eigen::Vector3d(-0.2, 0.6, 1.0).normalized())
            .toRotationMatrix() * 0.99;
    const ceres::AutoDiffCostFunction<BodyFieldEpisodeCost, 3, 3, 3, 3, 3, 1, 1, 3, 6, 3> cost(
        new BodyFieldEpisodeCost(w, 0.6, M, Eigen::Vector3d(-8.0, 25.0, 10.0), 0.35));
    std::vector<std::vector<double>> params = {
        Random(rng, 3, 30.0), Random(rng, 3, 30.0), Random(rng, 3, 30.0), Random(rng, 3, 30.0),
        Random(rng, 1, 3.0),  Random(rng, 1, 3.0),  Random(rng, 3, 20.0),
        {0.98, -0.01, 0.02, 1.03, 0.01, 0.99},      Random(rng, 3, 50.0)};
    std::string log;
    EXPECT_TRUE(CheckGradients(cost, &params, &log)) << log;
  }
}

// The episode's offset adds to the hard iron: the window's residual with
// offset o equals the plain window's with h + o, and is zero at the truth
// of a window disturbed by o.
TEST(MapCostsTest, BodyFieldEpisodeIsTheWindowWithATemporaryHardIron) {
  const Eigen::Vector3d F(3.0, 21.0, -43.0);
  const double theta = -0.3;
  const Eigen::Matrix3d R_lvl_body =
      Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d R_enu_body =
      Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R_lvl_body;
  const Eigen::Vector3d h(12.0, -25.0, 40.0), o(-30.0, 15.0, 22.0);
  const Eigen::Vector3d m = R_enu_body.transpose() * F + h + o;
  const double w[4] = {0.1, 0.2, 0.3, 0.4};
  const double s6[6] = {1.0, 0.0, 0.0, 1.0, 0.0, 1.0};
  const BodyFieldEpisodeCost episode(w, 0.5, R_lvl_body, m, 0.3);
  double r[3];
  ASSERT_TRUE(episode(F.data(), F.data(), F.data(), F.data(), &theta, &theta, h.data(), s6,
                      o.data(), r));
  for (double x : r) EXPECT_NEAR(x, 0.0, 1e-12);
  // Without the offset the window is off by exactly o / sigma.
  const double zero[3] = {0.0, 0.0, 0.0};
  ASSERT_TRUE(episode(F.data(), F.data(), F.data(), F.data(), &theta, &theta, h.data(), s6,
                      zero, r));
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(r[a], -o[a] / 0.3, 1e-9);
  const BodyFieldSampleCost plain(w, 0.5, R_lvl_body, m, 0.3);
  const Eigen::Vector3d h_total = h + o;
  double r_plain[3];
  ASSERT_TRUE(plain(F.data(), F.data(), F.data(), F.data(), &theta, &theta, h_total.data(), s6,
                    r_plain));
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(r_plain[a], 0.0, 1e-12);
}

TEST(MapCostsTest, LinearCombinationJacobiansAndValue) {
  std::mt19937 rng(5);
  const LinearCombinationCost cost({1.0, -2.0, 1.0}, 3, {0.5, -1.0, 2.0}, 0.25);
  std::vector<std::vector<double>> params = {Random(rng, 3, 10.0), Random(rng, 3, 10.0),
                                             Random(rng, 3, 10.0)};
  std::string log;
  EXPECT_TRUE(CheckGradients(cost, &params, &log)) << log;
  const double* p[3] = {params[0].data(), params[1].data(), params[2].data()};
  double r[3];
  ASSERT_TRUE(cost.Evaluate(p, r, nullptr));
  const double offset[3] = {0.5, -1.0, 2.0};
  for (int a = 0; a < 3; ++a)
    EXPECT_NEAR(r[a], (params[0][a] - 2.0 * params[1][a] + params[2][a] - offset[a]) / 0.25, 1e-12);
  // A linear field has zero second difference.
  const std::vector<double> f0 = {1.0, 2.0, 3.0}, f1 = {2.0, 4.0, 6.0}, f2 = {3.0, 6.0, 9.0};
  const LinearCombinationCost second({1.0, -2.0, 1.0}, 3, {}, 1.0);
  const double* q[3] = {f0.data(), f1.data(), f2.data()};
  ASSERT_TRUE(second.Evaluate(q, r, nullptr));
  for (double x : r) EXPECT_NEAR(x, 0.0, 1e-12);
}

// r = sum_b J_b x_b - r0 with blocks of different sizes (a stencil's
// nodes and a column's pieces).
TEST(MapCostsTest, DenseLinearJacobiansAndValue) {
  std::mt19937 rng(9);
  std::vector<Eigen::MatrixXd> J = {Eigen::MatrixXd::Random(2, 3), Eigen::MatrixXd::Random(2, 3),
                                    Eigen::MatrixXd::Random(2, 12)};
  const Eigen::VectorXd r0 = Eigen::Vector2d(0.5, -2.0);
  const DenseLinearCost cost(J, r0);
  ASSERT_EQ(cost.num_residuals(), 2);
  ASSERT_EQ(cost.parameter_block_sizes(), (std::vector<int32_t>{3, 3, 12}));
  std::vector<std::vector<double>> params = {Random(rng, 3, 10.0), Random(rng, 3, 10.0),
                                             Random(rng, 12, 50.0)};
  std::string log;
  EXPECT_TRUE(CheckGradients(cost, &params, &log)) << log;
  const double* p[3] = {params[0].data(), params[1].data(), params[2].data()};
  double r[2];
  ASSERT_TRUE(cost.Evaluate(p, r, nullptr));
  Eigen::Vector2d want = -r0;
  for (std::size_t b = 0; b < 3; ++b)
    want += J[b] * Eigen::Map<const Eigen::VectorXd>(params[b].data(), J[b].cols());
  EXPECT_NEAR(r[0], want[0], 1e-12);
  EXPECT_NEAR(r[1], want[1], 1e-12);
}

// A column's field per unit moment: one short piece is a point dipole; a
// column whose pieces share one vertical moment density lambda is two
// poles at its ends, B = mu0 / (4 pi) lambda (r_top / |r_top|^3 -
// r_bottom / |r_bottom|^3); beyond the reach nothing, and the taper is
// continuous.
TEST(ColumnModelTest, PiecesAreDipoleLinesAndTheReachTapers) {
  MapSolverOptions o;
  o.column_core_m = 1e-4;
  o.column_reach_m = 30.0;  // no taper within 20 m
  const Eigen::Vector2d p(2.0, 1.0);
  {
    o.column_piece_m = 0.1;
    const ColumnModel short_one({0, 0.0, 0.0, -0.05, 0.05}, o);
    ASSERT_EQ(short_one.Pieces(), 1);
    const Eigen::Vector3d m(3.0, -2.0, 7.0);
    const Eigen::Vector3d b = short_one.FieldMatrix(p) * m;
    const Eigen::Vector3d r(p.x(), p.y(), 0.0);
    const double n = r.norm();
    const Eigen::Vector3d dip = 0.1 * (3.0 * r * m.dot(r) / std::pow(n, 5) - m / std::pow(n, 3));
    EXPECT_LT((b - dip).norm(), 1e-3 * dip.norm()) << b.transpose() << " / " << dip.transpose();
  }
  o.column_piece_m = 0.5;
  const ColumnModel col({0, 0.0, 0.0, -1.5, 2.5}, o);
  ASSERT_EQ(col.Pieces(), 8);
  const double lambda = 20.0;  // A m^2 per metre, up
  Eigen::VectorXd y = Eigen::VectorXd::Zero(col.Parameters());
  for (int k = 0; k < col.Pieces(); ++k) y[3 * k + 2] = lambda * 0.5;
  const Eigen::Vector3d b = col.FieldMatrix(p) * y;
  const Eigen::Vector3d rt(p.x(), p.y(), -2.5), rb(p.x(), p.y(), 1.5);
  const Eigen::Vector3d poles =
      0.1 * lambda * (rt / std::pow(rt.norm(), 3) - rb / std::pow(rb.norm(), 3));
  EXPECT_LT((b - poles).norm(), 0.005 * poles.norm()) << b.transpose() << " / " << poles.transpose();
  // The reach: zero beyond it, the taper a smooth step over its last third.
  o.column_reach_m = 6.0;
  const ColumnModel reach({0, 0.0, 0.0, -1.5, 2.5}, o);
  EXPECT_TRUE(reach.Reaches({5.9, 0.0}));
  EXPECT_FALSE(reach.Reaches({6.1, 0.0}));
  EXPECT_EQ(reach.FieldMatrix({6.0, 0.5}).norm(), 0.0);
  const double inside = reach.FieldMatrix({3.99, 0.0}).norm(), full = col.FieldMatrix({3.99, 0.0}).norm();
  EXPECT_NEAR(inside, full, 1e-12 + 1e-9 * full);  // before the taper: untouched
  const double mid = reach.FieldMatrix({5.0, 0.0}).norm(), mid_full = col.FieldMatrix({5.0, 0.0}).norm();
  EXPECT_NEAR(mid, 0.5 * mid_full, 1e-9 * mid_full);  // halfway through the taper: half
}

TEST(MapCostsTest, TravelHeadingJacobiansAndWrap) {
  const TravelHeadingCost cost(DegToRad(170.0), DegToRad(-175.0), 0.3, DegToRad(4.0));
  std::vector<std::vector<double>> params = {{0.1}, {0.2}, {0.05}};
  std::string log;
  EXPECT_TRUE(CheckGradients(cost, &params, &log)) << log;
  // 170 - (-175) = 345 deg wraps to -15 deg; theta(t) = 0.7*0.1 + 0.3*0.2, mu = 0.05.
  const double* p[3] = {params[0].data(), params[1].data(), params[2].data()};
  double r = 0.0;
  ASSERT_TRUE(cost.Evaluate(p, &r, nullptr));
  EXPECT_NEAR(r * DegToRad(4.0), DegToRad(-15.0) + 0.13 - 0.05, 1e-12);
}

TEST(MapCostsTest, CurlFreeJacobiansAndPhysics) {
  std::mt19937 rng(9);
  const CurlFreeCost cost(0.05);
  std::vector<std::vector<double>> params = {Random(rng, 3, 30.0), Random(rng, 3, 30.0),
                                             Random(rng, 3, 30.0), Random(rng, 3, 30.0)};
  std::string log;
  EXPECT_TRUE(CheckGradients(cost, &params, &log)) << log;
  // The gradient of a potential (F = grad V, V = a x^2/2 + b x y + c y^2/2)
  // has no curl; a rotational field (-y, x) has curl 2.
  const double s = 0.5;
  const auto node = [&](double x, double y, bool rotational) {
    return rotational ? std::vector<double>{-y, x, 0.0}
                      : std::vector<double>{2.0 * x + 3.0 * y, 3.0 * x - 1.0 * y, 7.0};
  };
  for (bool rotational : {false, true}) {
    const std::vector<double> n00 = node(0, 0, rotational), n10 = node(s, 0, rotational),
                              n01 = node(0, s, rotational), n11 = node(s, s, rotational);
    const double* p[4] = {n00.data(), n10.data(), n01.data(), n11.data()};
    double r = 0.0;
    ASSERT_TRUE(cost.Evaluate(p, &r, nullptr));
    // r = curl * s / sigma.
    EXPECT_NEAR(r, rotational ? 2.0 * s / 0.05 : 0.0, 1e-9);
  }
}

TEST(MapCostsTest, NodePriorJacobiansAndPerAxisSigma) {
  const Eigen::Vector3d f0(1.2, 22.0, -42.6), sigma(25.0, 25.0, 5.0);
  const NodePriorCost cost(f0, sigma);
  std::vector<std::vector<double>> params = {{3.2, 17.0, -32.6}};
  std::string log;
  EXPECT_TRUE(CheckGradients(cost, &params, &log)) << log;
  const double* p[1] = {params[0].data()};
  double r[3] = {0.0, 0.0, 0.0};
  ASSERT_TRUE(cost.Evaluate(p, r, nullptr));
  EXPECT_NEAR(r[0], 2.0 / 25.0, 1e-12);
  EXPECT_NEAR(r[1], -5.0 / 25.0, 1e-12);
  EXPECT_NEAR(r[2], 10.0 / 5.0, 1e-12);  // the vertical axis under its own sigma
}

TEST(MapCostsTest, SoftIronScaleSeesOnlyTheTrace) {
  const double sigma = 0.002;
  const SoftIronScaleCost cost(3.0, sigma);
  // Upper triangle s00 s01 s02 s11 s12 s22 of S = diag(1.03, 0.97, 1.00)
  // plus off-diagonal terms: the same trace as the identity, zero residual.
  std::vector<std::vector<double>> params = {{1.03, 0.02, -0.01, 0.97, 0.015, 1.0}};
  std::string log;
  EXPECT_TRUE(CheckGradients(cost, &params, &log)) << log;
  const double* p[1] = {params[0].data()};
  double r = 1.0;
  ASSERT_TRUE(cost.Evaluate(p, &r, nullptr));
  EXPECT_NEAR(r, 0.0, 1e-9);
  // A 1 % isotropic scale: (tr - 3) / 3 = 0.01, i.e. 5 sigma.
  std::vector<double> scaled = {1.01, 0.0, 0.0, 1.01, 0.0, 1.01};
  p[0] = scaled.data();
  ASSERT_TRUE(cost.Evaluate(p, &r, nullptr));
  EXPECT_NEAR(r, 0.01 / sigma, 1e-9);
}

TEST(MapCostsTest, SoftIronAxisScaleSeesOnlyTheScaleAlongTheAxis) {
  const double sigma = 0.002;
  const Eigen::Matrix3d S0 = Eigen::Matrix3d::Identity();
  // Device level: the vertical is body z (given unnormalised: the cost
  // normalises it).
  const SoftIronAxisScaleCost level(Eigen::Vector3d(0.0, 0.0, -2.0), S0, sigma);
  // S = diag(1.03, 0.97, 1.00) plus xy coupling: the horizontal anisotropy
  // the survey observes, nothing along z.
  std::vector<std::vector<double>> params = {{1.03, 0.02, 0.0, 0.97, 0.0, 1.0}};
  std::string log;
  EXPECT_TRUE(CheckGradients(level, &params, &log)) << log;
  const double* p[1] = {params[0].data()};
  double r = 1.0;
  ASSERT_TRUE(level.Evaluate(p, &r, nullptr));
  EXPECT_NEAR(r, 0.0, 1e-12);
  // The vertical scale 1 % up with the trace held (horizontal 0.5 % down
  // each): invisible to SoftIronScaleCost, 5 sigma here.
  std::vector<double> split = {0.995, 0.0, 0.0, 0.995, 0.0, 1.01};
  p[0] = split.data();
  ASSERT_TRUE(level.Evaluate(p, &r, nullptr));
  EXPECT_NEAR(r, 0.01 / sigma, 1e-9);
  // A tilted device: v^T S v with the off-diagonal terms counted twice.
  const Eigen::Vector3d v = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
  Eigen::Matrix3d S;
  S << 1.02, 0.01, -0.03, 0.01, 0.98, 0.02, -0.03, 0.02, 1.01;
  const SoftIronAxisScaleCost tilted(v, S0, sigma);
  std::vector<std::vector<double>> tp = {{S(0, 0), S(0, 1), S(0, 2), S(1, 1), S(1, 2), S(2, 2)}};
  EXPECT_TRUE(CheckGradients(tilted, &tp, &log)) << log;
  p[0] = tp[0].data();
  ASSERT_TRUE(tilted.Evaluate(p, &r, nullptr));
  EXPECT_NEAR(r, (v.dot(S * v) - 1.0) / sigma, 1e-9);
}

// The circulation of a cell of the bilinear field (field_tiles.h) summed
// over a block of cells is the circulation around the block: mu0 I for a
// vertical line current inside it (its field sampled at the nodes; the
// trapezoid rule along the block's sides is close, not exact), 0 for a
// curl-free field (a linear one is exact on the grid), 0 for a block that
// does not hold the current.
TEST(VerticalCurrentTest, CellCirculationsAddUpToMu0TimesTheCurrent) {
  const GridSpec g = GridSpec::FromExtent(-10.0, -10.0, 10.0, 10.0, 0.5);
  const double I = 12.0;
  const Eigen::Vector2d at(0.3, -0.2);
  std::vector<double> line(3 * g.NodeCount()), grad(3 * g.NodeCount());
  for (std::size_t k = 0; k < g.NodeCount(); ++k) {
    const Eigen::Vector2d r = g.NodePosition(k) - at;
    line[3 * k] = -0.2 * I * r.y() / r.squaredNorm();  // mu0 I / (2 pi r), counter-clockwise
    line[3 * k + 1] = 0.2 * I * r.x() / r.squaredNorm();
    const Eigen::Vector2d p = g.NodePosition(k);
    grad[3 * k] = 2.0 * p.x() + 3.0 * p.y();  // grad of x^2 + 3 x y - y^2 / 2
    grad[3 * k + 1] = 3.0 * p.x() - p.y();
  }
  const auto block = [&](const std::vector<double>& F, int i0, int j0, int n) {
    double sum = 0.0;
    for (int j = j0; j < j0 + n; ++j)
      for (int i = i0; i < i0 + n; ++i) sum += mapper_internal::CellCirculation_uT_m(g, F, i, j);
    return sum;
  };
  const double mu0_I = 4e-7 * kPi * 1e6 * I;  // 15.08 uT m
  // 10 x 10 cells (5 m) around the current, whose cell is (20, 19).
  EXPECT_NEAR(block(line, 15, 14, 10), mu0_I, 0.01 * mu0_I);
  EXPECT_NEAR(block(line, 18, 17, 4), mu0_I, 0.03 * mu0_I);
  EXPECT_NEAR(block(line, 25, 25, 6), 0.0, 0.01 * mu0_I);  // beside it
  EXPECT_NEAR(block(grad, 3, 5, 12), 0.0, 1e-9);
}

// Two currents 0.85 m apart with 1-m holes: each lies in the other's hole.
// Each shared cell counts for the current on it, else the nearer one, so
// each reads its own current (counting every cell of its hole, b would read
// 5.4 A; giving a shared cell to the first listed, 9.5 and -3.5 A) and no
// cell (no circulation) is counted twice, whatever the order.
TEST(VerticalCurrentTest, OverlappingHolesSplitTheirCells) {
  const GridSpec g = GridSpec::FromExtent(-10.0, -10.0, 10.0, 10.0, 0.5);
  const Eigen::Vector2d a(-0.3, 0.1), b(0.55, 0.1);
  const double Ia = 10.0, Ib = -4.0;
  std::vector<double> F(3 * g.NodeCount());
  for (std::size_t k = 0; k < g.NodeCount(); ++k) {
    const Eigen::Vector2d p = g.NodePosition(k);
    F[3 * k] = 2.0 * p.x() + 3.0 * p.y();  // a curl-free part: grad of x^2 + 3 x y - y^2 / 2
    F[3 * k + 1] = 3.0 * p.x() - p.y();
    for (const auto& [at, I] : {std::pair{a, Ia}, std::pair{b, Ib}}) {
      const Eigen::Vector2d r = p - at;
      F[3 * k] += -0.2 * I * r.y() / r.squaredNorm();  // mu0 I / (2 pi r), counter-clockwise
      F[3 * k + 1] += 0.2 * I * r.x() / r.squaredNorm();
    }
  }
  const std::vector<mapper_internal::HoleCurrent> m =
      mapper_internal::MeasureHoleCurrents(g, F, {a, b}, 1.0);
  ASSERT_EQ(m.size(), 2u);
  EXPECT_NEAR(m[0].current_A, Ia, 0.03 * std::abs(Ia));
  EXPECT_NEAR(m[1].current_A, Ib, 0.03 * std::abs(Ia));
  std::size_t in_a = 0, in_b = 0, in_union = 0;
  for (int j = 0; j + 1 < g.ny; ++j)
    for (int i = 0; i + 1 < g.nx; ++i) {
      in_a += mapper_internal::CellInCurlHole(g, i, j, {a}, 1.0);
      in_b += mapper_internal::CellInCurlHole(g, i, j, {b}, 1.0);
      in_union += mapper_internal::CellInCurlHole(g, i, j, {a, b}, 1.0);
    }
  ASSERT_LT(in_union, in_a + in_b);  // the holes do overlap
  EXPECT_EQ(m[0].cells + m[1].cells, in_union);
  EXPECT_GT(m[0].cells, 0u);
  EXPECT_GT(m[1].cells, 0u);
  const std::vector<mapper_internal::HoleCurrent> swapped =
      mapper_internal::MeasureHoleCurrents(g, F, {b, a}, 1.0);
  EXPECT_NEAR(swapped[0].current_A, m[1].current_A, 1e-9);
  EXPECT_EQ(swapped[1].cells, m[0].cells);
  // Apart, each has its whole hole; a hole off the grid has none.
  const std::vector<mapper_internal::HoleCurrent> apart =
      mapper_internal::MeasureHoleCurrents(g, F, {a, {6.0, 6.0}, {30.0, 0.0}}, 1.0);
  EXPECT_EQ(apart[0].cells, in_a);
  EXPECT_NEAR(apart[1].current_A, 0.0, 0.05);
  EXPECT_EQ(apart[2].cells, 0u);
}

// The cells without the curl-free term: centre within the radius, or the
// current on the cell (also on its border: every cell it touches).
TEST(VerticalCurrentTest, CellsAroundACurrentLoseTheCurlTerm) {
  const GridSpec g = GridSpec::FromExtent(0.0, 0.0, 10.0, 10.0, 0.5);
  const auto count = [&](const Eigen::Vector2d& at, double radius) {
    int n = 0;
    for (int j = 0; j + 1 < g.ny; ++j)
      for (int i = 0; i + 1 < g.nx; ++i) n += mapper_internal::CellInCurlHole(g, i, j, {at}, radius);
    return n;
  };
  EXPECT_EQ(count({5.1, 5.1}, 0.01), 1);    // inside one cell
  EXPECT_EQ(count({5.0, 5.1}, 0.01), 2);    // on an edge
  EXPECT_EQ(count({5.0, 5.0}, 0.01), 4);    // on a node
  EXPECT_EQ(count({5.25, 5.25}, 1.0), 13);  // a cell centre: itself and 12 centres within 1 m
  EXPECT_EQ(count({10.0, 10.0}, 0.01), 1);  // the grid's corner
  EXPECT_EQ(count({20.0, 5.0}, 1.0), 0);    // off the grid
  EXPECT_FALSE(mapper_internal::CellInCurlHole(g, 3, 3, {}, 1.0));
}

}  // namespace
}  // namespace magmap
