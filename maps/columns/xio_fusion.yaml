# Column map for the x-io Technologies Fusion example recording
# (../shared/data/real/xio_fusion/sensor_data.csv): one CSV with a header,
# time in s, gyro in deg/s, accelerometer in g, magnetometer in uT.
#   magmap log info sensor_data.csv --format columns --column-map maps/columns/xio_fusion.yaml
magmap_column_map: 1
name: xio_fusion
description: >
  x-io Fusion AHRS example input, 135 s at 100 Hz. The magnetometer is
  sample-and-hold (about 8 Hz of new values): only rows with a new value are
  kept as mag samples, the repeats are counted as mag:held.
device: x-io Technologies (Fusion example data)
axes: unknown          # the upstream examples use NWU for the earth frame; the body axes are not documented
time_origin: first
tables:
  - delimiter: ","
    header: true
    time: {column: "Time (s)", unit: s}
    gyro:
      columns: ["Gyroscope X (deg/s)", "Gyroscope Y (deg/s)", "Gyroscope Z (deg/s)"]
      unit: deg/s
    acc:
      columns: ["Accelerometer X (g)", "Accelerometer Y (g)", "Accelerometer Z (g)"]
      unit: g
    mag:
      columns: ["Magnetometer X (uT)", "Magnetometer Y (uT)", "Magnetometer Z (uT)"]
      unit: uT
      calibrated: true     # "already roughly calibrated" (README)
      sample_and_hold: true
