# calib: device calibration (magnetometer hard/soft iron, gyro bias/scale,
# step-length model) and device profiles. Issue #6 fills it; until then it
# carries its dependencies only.
magmap_add_library(calib PUBLIC_LIBS magmap::navcore)
