# Column map for the Kok & Solin 1D magnetic SLAM walks
# (../shared/data/real/kok_solin_1d_magslam/csv/*.csv): one CSV with a header,
# magnetometer in uT (sensor frame), ARKit orientation quaternion w x y z and
# ARKit position in m (visual-inertial odometry, used as ground truth).
magmap_column_map: 1
name: kok_solin_1d_magslam
description: Hand-held iPad, magnetometer ~10 Hz with ARKit pose.
device: Apple iPad
axes: unknown       # iPad sensor frame; the upstream code rotates it by rotz(-pi/2) into ARKit's
time_origin: first
tables:
  - delimiter: ","
    header: true
    time: {column: t_s, unit: s}
    mag: {columns: [mag_x_uT, mag_y_uT, mag_z_uT], unit: uT, calibrated: true}
    orientation: {columns: [quat_w, quat_x, quat_y, quat_z], order: wxyz}
    reference: {columns: [pos_x_m, pos_y_m, pos_z_m], unit: m, frame: local}
