# Column map for the Inria Tyrex attitude benchmark recordings
# (../shared/data/real/tyrex_attitude/datasets/android/<recording>/): one
# space-separated text file per Android sensor, time in s since the
# recording's start (record.properties gives StartTime in Unix s), plus the
# Qualisys ground truth in ../../qualisys/<recording>.csv when it exists.
# Give any file of the recording folder (or the folder) as the data path:
#   magmap log info .../Guillaume_Nexus5_Dist_Texting/accelerometer.txt \
#       --format columns --column-map maps/columns/tyrex_attitude.yaml
magmap_column_map: 1
name: tyrex_attitude
description: >
  LG Nexus 5 (Android 6), acc and gyro 200 Hz, magnetometer 50 Hz (raw with
  Android's hard-iron estimate, and calibrated), rotation vector ~200 Hz;
  Qualisys position at 60 Hz shifted onto the phone's time with the
  recording's timeAlignment.txt (Qualisys time = phone time + offset).
device: LGE Nexus 5
axes: android
time_origin: zero          # t = 0 is the recording start, StartTime in record.properties
start_time: {properties: record.properties, key: StartTime, unit: s, at: time_zero}
tables:
  - file: accelerometer.txt
    delimiter: whitespace
    time: {column: 0, unit: s}
    acc: {columns: [1, 2, 3], unit: m/s^2}
  - file: gyroscope.txt           # TYPE_GYROSCOPE_UNCALIBRATED: rate, then Android's drift estimate
    delimiter: whitespace
    time: {column: 0, unit: s}
    gyro: {columns: [1, 2, 3], unit: rad/s}
  - file: magnetometer-calibrated.txt   # TYPE_MAGNETIC_FIELD
    delimiter: whitespace
    time: {column: 0, unit: s}
    mag: {columns: [1, 2, 3], unit: uT, calibrated: true}
  - file: magnetometer.txt        # TYPE_MAGNETIC_FIELD_UNCALIBRATED: raw, then the bias
    delimiter: whitespace
    time: {column: 0, unit: s}
    mag_raw: {columns: [1, 2, 3], unit: uT}
    mag_bias: {columns: [4, 5, 6], unit: uT}
  - file: rotation-vector.txt     # qx qy qz qw, heading accuracy (rad, not read)
    delimiter: whitespace
    time: {column: 0, unit: s}
    orientation: {columns: [1, 2, 3, 4], order: xyzw}
  - file: "../../qualisys/{dir}.csv"   # t_s, pos_x_m, pos_y_m, pos_z_m, rot_0..rot_8
    optional: true                # the calibration captures have no ground truth
    header: true
    missing: [nan]                # frames where the tracking was lost
    time: {column: t_s, unit: s, offset_file: timeAlignment.txt, offset_sign: -1}
    reference: {columns: [pos_x_m, pos_y_m, pos_z_m], unit: m, frame: local}
