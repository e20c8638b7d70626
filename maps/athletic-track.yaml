# athletic-track: a standard 400 m outdoor track in the open (lane 1, two
# 84.39 m straights and two bends of 36.8 m radius), walked three laps with
# GPS available all the time: the classic design's first test (step
# calibration and heading against GPS). Waist-mounted IMU (FLU axes).
# The origin is the centre of the infield; the walker starts at the start
# of the home straight (south side) heading east, counter-clockwise.
site:
  name: athletic-track
  origin: {lat_deg: 46.51790, lon_deg: 6.59780, height_m: 375.0}   # Lausanne, by the lake
  date: 2026-05-12
  start_time_utc: "16:30:00"
  seed: 11
  floors:
    - {id: 0, name: ground, height_m: 0.0}
  grid: {min_m: [-90, -50], max_m: [90, 50], spacing_m: 1.0, height_above_floor_m: 1.0}

sources:
  columns:
    # Floodlight and lamp masts outside the track, 9 m from lane 1.
    - name: masts
      positions_m: [[-42.2, -45.8], [50.15, -45.1], [71.63, -35.08], [85.23, -15.66], [87.3, 7.95], [77.28, 29.44], [57.86, 43.04], [0, 45.8], [-57.86, 43.04], [-77.28, 29.44], [-87.3, 7.95], [-85.23, -15.66], [-71.63, -35.08], [-50.15, -45.1]]
      height_m: 12
      volume_m3: 0.15
      chi_axial: 60
      remanent_std_Am2: 10
      dipole_spacing_m: 1.0
      core_radius_m: 0.2
  conductors:
    # Buried supply cable to the masts along the home straight, 0.6 m deep.
    - {name: mast-supply, points_m: [[-60, -46, -0.6], [60, -46, -0.6]], current_A: 6,
       ac_amplitude_A: 4}

device:
  name: waist IMU (simulated)
  mount: waist               # FLU axes: x forward, y left, z up
  mount_offset_deg: {yaw: 0, pitch: 0, roll: 0}
  seed: 21
  rates_hz: {acc: 100, gyro: 100, mag: 100, pressure: 25, gnss: 1}
  gnss: {sigma_h_m: 1.8, sigma_v_m: 3.5, tau_s: 60, multipath_rate_per_h: 1}

routes:
  - name: track
    speed_mps: 1.4
    closed: true
    laps: 3
    checkpoints: listed          # every fifth point (lane markings at known places)
    points:
      - {p: [-42.2, -36.8], checkpoint: true}
      - [-21.1, -36.8]
      - [0, -36.8]
      - [21.1, -36.8]
      - [42.2, -36.8]
      - {p: [45.4, -36.66], checkpoint: true}
      - [48.59, -36.24]
      - [51.72, -35.55]
      - [54.78, -34.58]
      - [57.75, -33.35]
      - {p: [60.59, -31.87], checkpoint: true}
      - [63.3, -30.14]
      - [65.85, -28.19]
      - [68.22, -26.02]
      - [70.39, -23.65]
      - {p: [72.34, -21.11], checkpoint: true}
      - [74.06, -18.4]
      - [75.55, -15.55]
      - [76.78, -12.59]
      - [77.74, -9.52]
      - {p: [78.44, -6.39], checkpoint: true}
      - [78.85, -3.21]
      - [79, 0]
      - [78.85, 3.21]
      - [78.44, 6.39]
      - {p: [77.74, 9.52], checkpoint: true}
      - [76.78, 12.59]
      - [75.55, 15.55]
      - [74.06, 18.4]
      - [72.34, 21.11]
      - {p: [70.39, 23.65], checkpoint: true}
      - [68.22, 26.02]
      - [65.85, 28.19]
      - [63.3, 30.14]
      - [60.6, 31.87]
      - {p: [57.75, 33.35], checkpoint: true}
      - [54.78, 34.58]
      - [51.72, 35.55]
      - [48.59, 36.24]
      - [45.4, 36.66]
      - {p: [42.2, 36.8], checkpoint: true}
      - [21.1, 36.8]
      - [0, 36.8]
      - [-21.1, 36.8]
      - [-42.2, 36.8]
      - {p: [-45.4, 36.66], checkpoint: true}
      - [-48.59, 36.24]
      - [-51.72, 35.55]
      - [-54.78, 34.58]
      - [-57.75, 33.35]
      - {p: [-60.59, 31.87], checkpoint: true}
      - [-63.3, 30.14]
      - [-65.85, 28.19]
      - [-68.22, 26.02]
      - [-70.39, 23.65]
      - {p: [-72.34, 21.11], checkpoint: true}
      - [-74.06, 18.4]
      - [-75.55, 15.55]
      - [-76.78, 12.59]
      - [-77.74, 9.52]
      - {p: [-78.44, 6.39], checkpoint: true}
      - [-78.85, 3.21]
      - [-79, 0]
      - [-78.85, -3.21]
      - [-78.44, -6.39]
      - {p: [-77.74, -9.52], checkpoint: true}
      - [-76.78, -12.59]
      - [-75.55, -15.55]
      - [-74.06, -18.4]
      - [-72.34, -21.11]
      - {p: [-70.39, -23.65], checkpoint: true}
      - [-68.22, -26.02]
      - [-65.85, -28.19]
      - [-63.3, -30.14]
      - [-60.6, -31.87]
      - {p: [-57.75, -33.35], checkpoint: true}
      - [-54.78, -34.58]
      - [-51.72, -35.55]
      - [-48.59, -36.24]
      - [-45.4, -36.66]
