// Device profiles: JSON round trip and the errors for files that are not
// profiles.
#include "magmap/calib/device_profile.h"

#include <cstdio>
#include <fstream>

#include <gtest/gtest.h>

#include "magmap/navcore/errors.h"

namespace magmap {
namespace {

DeviceProfile SampleProfile() {
  DeviceProfile p;
  p.device = "Nexus 5";
  p.date = "2026-03-01";
  p.axes = "android";
  p.has_mag = true;
  p.mag.model = MagModel::kDiagonal;
  p.mag.hard_iron_uT = Eigen::Vector3d(58.6, -56.1, 409.8);
  p.mag.soft_iron = Eigen::Vector3d(1.01, 0.99, 1.0).asDiagonal();
  p.field_uT = 46.9;
  p.field_from_wmm = true;
  p.residual_rms_uT = 0.4;
  p.coverage_pct = 72.9;
  p.has_gyro = true;
  p.gyro.bias_radps = Eigen::Vector3d(0.01, -0.02, 0.003);
  p.gyro.scale.z() = 1.01;
  p.gyro.scale_measured[2] = true;
  p.has_step = true;
  p.step_linear.a_m = 0.31;
  p.step_linear.b_m_per_hz = 0.24;
  p.weinberg_k = 0.47;
  p.gates.push_back({"residual_rms", 0.8, 2.0, "%", true, true, ""});
  p.passed = true;
  p.notes.push_back("a note");
  return p;
}

TEST(DeviceProfileTest, SaveAndLoadRoundTrip) {
  const DeviceProfile p = SampleProfile();
  const std::string path = ::testing::TempDir() + "/profile_roundtrip.json";
  SaveDeviceProfile(p, path);
  const DeviceProfile q = LoadDeviceProfile(path);
  EXPECT_EQ(q.device, p.device);
  EXPECT_EQ(q.date, p.date);
  EXPECT_EQ(q.mag.model, MagModel::kDiagonal);
  EXPECT_TRUE(q.mag.hard_iron_uT.isApprox(p.mag.hard_iron_uT));
  EXPECT_TRUE(q.mag.soft_iron.isApprox(p.mag.soft_iron));
  EXPECT_TRUE(q.field_from_wmm);
  EXPECT_TRUE(q.gyro.bias_radps.isApprox(p.gyro.bias_radps));
  EXPECT_TRUE(q.gyro.scale_measured[2]);
  EXPECT_TRUE(std::isnan(q.gyro.temperature_C));  // NaN travels as null
  EXPECT_DOUBLE_EQ(q.step_linear.b_m_per_hz, 0.24);
  EXPECT_DOUBLE_EQ(q.weinberg_k, 0.47);
  ASSERT_EQ(q.gates.size(), 1u);
  EXPECT_EQ(q.gates[0].name, "residual_rms");
  EXPECT_TRUE(q.passed);
  EXPECT_FALSE(q.has_swing);
  std::remove(path.c_str());
}

TEST(DeviceProfileTest, RejectsWhatIsNotAProfile) {
  const std::string good = DeviceProfileToJson(SampleProfile());
  EXPECT_THROW(DeviceProfileFromJson("{not json", "p.json"), InputError);
  EXPECT_THROW(DeviceProfileFromJson("{\"format\": \"other\"}", "p.json"), InputError);
  // Make S asymmetric: change its first off-diagonal zero.
  try {
    std::string text = good;
    const std::size_t pos = text.find("\"soft_iron\"");
    ASSERT_NE(pos, std::string::npos);
    const std::size_t zero = text.find("0.0", pos);
    ASSERT_NE(zero, std::string::npos);
    text.replace(zero, 3, "0.3");
    DeviceProfileFromJson(text, "p.json");
    FAIL() << "an asymmetric soft iron was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("soft_iron"), std::string::npos) << e.what();
  }
  EXPECT_THROW(LoadDeviceProfile("/nonexistent/profile.json"), InputError);
}

}  // namespace
}  // namespace magmap
