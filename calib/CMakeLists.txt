# calib: device calibration (magnetometer hard/soft iron, compass swing, gyro
# bias/scale, step-length model), its quality gates and device profiles.
# Ceres, fmt and nlohmann_json stay private: the public headers need Eigen
# and navcore only.
magmap_add_library(calib
  SOURCES
    src/calibration_gates.cc
    src/compass_swing.cc
    src/device_calibration.cc
    src/device_profile.cc
    src/ellipsoid_fit.cc
    src/gyro_calibration.cc
    src/mag_alignment.cc
    src/mag_calibration.cc
    src/step_length_calibration.cc
  PUBLIC_LIBS magmap::navcore
  PRIVATE_LIBS Ceres::ceres fmt::fmt nlohmann_json::nlohmann_json)
