# Column map for the nliaudat HMC5883L capture
# (../shared/data/real/nliaudat_magcal/mag_out_sample.txt): x,y,z in uT, one
# sample per line, no time stamps. The samples are placed 1 s apart in their
# order of acquisition (the true rate is not known), so times and rates read
# from this log mean nothing.
magmap_column_map: 1
name: nliaudat_magcal
description: Raw (uncalibrated) HMC5883L magnetometer through ESPHome, no time stamps.
device: Honeywell HMC5883L
axes: unknown
tables:
  - delimiter: ","
    time: {rate_hz: 1}
    mag: {columns: [0, 1, 2], unit: uT, calibrated: false}
