// The online fit of the device's residual horizontal field error
// (field_fit.h) against its own Kalman filter equations: a block the turn
// filter thinned is a weaker measurement by its sample count, and the
// correction's variance follows what the headings seen so far tell.
#include <cmath>

#include <gtest/gtest.h>

#include "magmap/navcore/field_fit.h"
#include "magmap/navcore/frames.h"

namespace magmap {
namespace {

constexpr double kH_uT = 21.0;           // horizontal field at mid latitudes
constexpr int kSamplesPerWindow = 100;
constexpr double kTight = 1e-12;         // the same arithmetic: rounding only

// One block of 11 one-second windows (block_s 10 s: the update runs at the
// 11th window's end) of samples at theta with residual r; of each window's
// kSamplesPerWindow samples, `taught` teach.
void FeedBlock(HorizontalFieldFit* fit, double t0_s, double theta_rad, double r_uT, int taught) {
  for (int w = 1; w <= 11; ++w) {
    for (int k = 0; k < kSamplesPerWindow; ++k) fit->AddSample(r_uT, theta_rad, k < taught);
    fit->EndWindow(t0_s + w, true);
  }
}

// The posterior of one scalar update z = H x + v from the fit's prior.
Eigen::Vector3d ExpectedAfterOneBlock(const HorizontalFieldFit::Options& o, double theta_rad,
                                      double r_uT, double R) {
  const Eigen::Matrix3d P = Eigen::Vector3d(o.prior_offset_sigma_uT * o.prior_offset_sigma_uT,
                                            o.prior_error_sigma_uT * o.prior_error_sigma_uT,
                                            o.prior_error_sigma_uT * o.prior_error_sigma_uT)
                                .asDiagonal();
  const Eigen::Vector3d H(1.0, std::cos(theta_rad), std::sin(theta_rad));
  return P * H / (H.dot(P * H) + R) * r_uT;
}

// A block of which the turn filter left a tenth teaches with ten times the
// variance of a full block (R = sigma_b^2 n_all / n); a full one with
// sigma_b^2. Without the count the thinned block would move the fit as
// far as a full one.
TEST(CompassFieldFitTest, AThinnedBlockWeighsLessByItsSampleCount) {
  const HorizontalFieldFit::Options o;
  const double theta = 0.3, r = 0.5;
  const double R = o.block_sigma_uT * o.block_sigma_uT;
  HorizontalFieldFit full(o), thinned(o);
  FeedBlock(&full, 0.0, theta, r, kSamplesPerWindow);
  FeedBlock(&thinned, 0.0, theta, r, kSamplesPerWindow / 10);
  ASSERT_EQ(full.updates(), 1);
  ASSERT_EQ(thinned.updates(), 1);
  EXPECT_LT((full.x() - ExpectedAfterOneBlock(o, theta, r, R)).norm(), kTight);
  EXPECT_LT((thinned.x() - ExpectedAfterOneBlock(o, theta, r, 10.0 * R)).norm(), kTight);
  // The thinned block's correction is visibly smaller (not a rounding).
  EXPECT_LT(thinned.x().norm(), 0.95 * full.x().norm());
  // Its posterior is wider too.
  EXPECT_GT(thinned.P().trace(), full.P().trace());
}

// A window entirely in a turn teaches nothing and starts no block.
TEST(CompassFieldFitTest, AWindowOfTurningSamplesAloneTeachesNothing) {
  HorizontalFieldFit fit{HorizontalFieldFit::Options{}};
  FeedBlock(&fit, 0.0, 0.0, 0.5, 0);
  EXPECT_EQ(fit.updates(), 0);
  EXPECT_FALSE(fit.usable());
  EXPECT_EQ(fit.Correction(0.0, kH_uT), 0.0);
  EXPECT_EQ(fit.CorrectionVar(0.0, kH_uT), 0.0);
}

// Blocks at one field azimuth theta_0 tell e only along u(theta_0): the
// correction at theta_0 (it needs e along u'(theta_0), the other
// direction) keeps its prior variance, while after blocks at four
// azimuths 90 degrees apart both directions are known.
TEST(CompassFieldFitTest, CorrectionVarianceShrinksOnlyOnceTheHeadingsHaveSpread) {
  const HorizontalFieldFit::Options o;
  const double prior_var = o.prior_error_sigma_uT * o.prior_error_sigma_uT / (kH_uT * kH_uT);
  HorizontalFieldFit fit(o);
  double t = 0.0;
  for (int b = 0; b < 3; ++b, t += 11.0) FeedBlock(&fit, t, 0.0, 0.2, kSamplesPerWindow);
  ASSERT_TRUE(fit.usable());
  // theta 0: the correction is e_x / H, and e_x is unobserved (sin 0 = 0);
  // only its random walk over the 22 s between blocks adds to the prior.
  const double grown = o.error_drift_uT_sqrt_s * o.error_drift_uT_sqrt_s * 22.0 / (kH_uT * kH_uT);
  EXPECT_NEAR(fit.CorrectionVar(0.0, kH_uT), prior_var + grown, 1e-9);
  for (double theta : {0.5 * kPi, kPi, 1.5 * kPi}) {
    for (int b = 0; b < 3; ++b, t += 11.0) FeedBlock(&fit, t, theta, 0.2, kSamplesPerWindow);
  }
  for (double theta : {0.0, 0.25 * kPi, 0.5 * kPi, kPi})
    EXPECT_LT(fit.CorrectionVar(theta, kH_uT), 0.25 * prior_var) << theta;
}

}  // namespace
}  // namespace magmap
