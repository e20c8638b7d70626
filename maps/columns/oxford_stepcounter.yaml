# Column map for the Oxford step-counter validation files
# (../shared/data/real/oxford_stepcounter/validation/*.csv): no header;
# time in ns since boot, acc x y z in m/s^2, then three cumulative step
# counts (algorithm, ground truth, hardware counter) that are not sensor
# samples and are not read. The file name ends in the Unix time (ms) of the
# recording's start.
magmap_column_map: 1
name: oxford_stepcounter
description: Samsung Galaxy S6 accelerometer at 100 Hz with ground-truth step counts.
device: Samsung Galaxy S6
axes: android
time_origin: first
start_time: {file_name_pattern: "*_{time}.csv", unit: ms, at: first_sample}
tables:
  - delimiter: ","
    time: {column: 0, unit: ns}
    acc: {columns: [1, 2, 3], unit: m/s^2}
