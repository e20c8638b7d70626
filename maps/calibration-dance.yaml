# calibration-dance: a phone turned through many orientations in an
# undisturbed place (the middle of a lawn, no source within 50 m), for
# magnetometer hard/soft-iron and gyro calibration. The device's hard and
# soft iron are set here (not drawn), so the true calibration is known:
# mag_raw = S mag_true + h with S and h below (also written to
# truth_device.json). The sequence turns the phone about its own axes
# (Android axes: x right, y top, z out of the screen) and about oblique axes
# so the measured field covers the whole sphere.
site:
  name: calibration-dance
  origin: {lat_deg: 46.52300, lon_deg: 6.57900, height_m: 390.0}
  date: 2026-03-02
  start_time_utc: "11:00:00"
  seed: 59
  floors:
    - {id: 0, name: ground, height_m: 0.0}
  grid: {min_m: [-10, -10], max_m: [10, 10], spacing_m: 0.5}

device:
  name: phone (simulated)
  mount: handheld
  mount_offset_deg: {yaw: 0, pitch: 0, roll: 0}   # held flat, top toward the start azimuth
  seed: 61
  rates_hz: {acc: 100, gyro: 100, mag: 100, pressure: 25, gnss: 1}
  mag: {noise_std_uT: 0.4, quantum_uT: 0.15, hard_iron_uT: [22.0, -14.0, 35.0],
        hard_iron_std_uT: 0, soft_iron: [[1.06, 0.04, -0.02], [0.04, 0.95, 0.03], [-0.02, 0.03, 1.02]],
        scale_std: 0, misalignment_std_deg: 0}
  gyro: {bias_dps: [0.4, -0.25, 0.15], bias_std_dps: 0}

routes:
  - name: dance
    type: rotations
    position_m: [0, 0]
    initial_azimuth_deg: 0
    start_still_s: 10
    end_still_s: 10
    steps:
      - {axis: z, angle_deg: 360, duration_s: 8, pause_s: 2}     # flat, a full turn
      - {axis: z, angle_deg: -360, duration_s: 8, pause_s: 2}
      - {axis: x, angle_deg: 360, duration_s: 8, pause_s: 2}     # tumble top over
      - {axis: y, angle_deg: 360, duration_s: 8, pause_s: 2}     # roll over the long side
      - {axis: x, angle_deg: 90, duration_s: 2, pause_s: 1}      # stand it up
      - {axis: y, angle_deg: 360, duration_s: 8, pause_s: 2}     # turn it upright
      - {axis: x, angle_deg: -90, duration_s: 2, pause_s: 1}
      - {axis: [1, 1, 0], angle_deg: 360, duration_s: 8, pause_s: 2}
      - {axis: [1, 0, 1], angle_deg: 360, duration_s: 8, pause_s: 2}
      - {axis: [0, 1, 1], angle_deg: -360, duration_s: 8, pause_s: 2}
      - {axis: [1, -1, 1], angle_deg: 360, duration_s: 8, pause_s: 2}
      - {axis: y, angle_deg: 180, duration_s: 4, pause_s: 1}     # face down
      - {axis: z, angle_deg: 360, duration_s: 8, pause_s: 2}
      - {axis: y, angle_deg: -180, duration_s: 4, pause_s: 1}
      - {axis: [-1, 1, 1], angle_deg: 360, duration_s: 8, pause_s: 2}
      - {axis: z, angle_deg: 720, duration_s: 12, pause_s: 2}    # two slow flat turns
