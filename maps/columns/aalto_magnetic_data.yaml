# Column map for the Aalto magnetic-field mapping data (Solin et al. 2018)
# (../shared/data/real/aalto_magnetic_data/data/{nexus,invensense}/): three
# headerless CSV files per sequence k whose rows line up one to one:
# k-time.csv (s), k-loc.csv (Vicon x, y in m), k-mag.csv (uT, calibrated and
# already rotated into the Vicon frame by the authors). One map serves both
# sensors; give any of the three files of a sequence as the data path:
#   magmap log info .../data/nexus/1-mag.csv --format columns \
#       --column-map maps/columns/aalto_magnetic_data.yaml
magmap_column_map: 1
name: aalto_magnetic_data
description: >
  Magnetometer (Nexus 5 AK8963 or InvenSense MPU-9150) at 50 Hz with Vicon
  x, y ground truth, on a robot. The field vectors are in the Vicon frame,
  not the sensor frame (the authors removed the orientation).
device: "{dir}"
axes: unknown
time_origin: first
key_pattern: "{key}-*.csv"     # 1-mag.csv, 1-loc.csv, 1-time.csv -> {key} = 1
tables:
  - files: ["{key}-time.csv", "{key}-loc.csv", "{key}-mag.csv"]   # columns 0 | 1 2 | 3 4 5
    delimiter: ","
    time: {column: 0, unit: s}
    reference: {columns: [1, 2], unit: m, frame: local}
    mag: {columns: [3, 4, 5], unit: uT, calibrated: true}
