# dr-loop: GNSS calibration over 540 m of open ground (a rectangle walked
# with fixes), a 10 s stop, then a 3 km closed loop walked in pure dead
# reckoning: no GNSS fix at all after the stop (segments flagged gnss:
# false). The loop ends where it began, so the DR error shows as the loop
# closure error; the classic design's third test. Waist IMU.
site:
  name: dr-loop
  origin: {lat_deg: 46.52200, lon_deg: 6.57500, height_m: 410.0}
  date: 2026-09-03
  start_time_utc: "08:00:00"
  seed: 37
  floors:
    - {id: 0, name: ground, height_m: 0.0}

sources:
  dipole_cutoff_m: 20
  dipole_rows:
    # Parked cars along some of the streets.
    - {name: cars-0, from_m: [-8, 22.5, 0.6], to_m: [-174.25, 22.5, 0.6], spacing_m: 6, probability: 0.4, moment_std_Am2: 60, core_radius_m: 1.0}
    - {name: cars-1, from_m: [-634.16, -69.16, 0.6], to_m: [-771.08, 136.23, 0.6], spacing_m: 6, probability: 0.4, moment_std_Am2: 60, core_radius_m: 1.0}
    - {name: cars-2, from_m: [-502.67, 551.13, 0.6], to_m: [-226.95, 516.66, 0.6], spacing_m: 6, probability: 0.4, moment_std_Am2: 60, core_radius_m: 1.0}
    - {name: cars-3, from_m: [185.23, 595.36, 0.6], to_m: [308.99, 437.85, 0.6], spacing_m: 6, probability: 0.4, moment_std_Am2: 60, core_radius_m: 1.0}
    - {name: cars-4, from_m: [126.44, 185.83, 0.6], to_m: [27.79, 76.22, 0.6], spacing_m: 6, probability: 0.4, moment_std_Am2: 60, core_radius_m: 1.0}
  columns:
    # Lamp posts beside the path every 35 m.
    - {name: lamps-0, line: {from_m: [-8, 18.8], to_m: [-174.25, 18.8], spacing_m: 35}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-1, line: {from_m: [-188.74, 15.18], to_m: [-356.88, -74.49], spacing_m: 35}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-2, line: {from_m: [-372.5, -78.4], to_m: [-623.8, -78.4], spacing_m: 35}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-3, line: {from_m: [-637.24, -71.21], to_m: [-774.16, 134.18], spacing_m: 35}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-4, line: {from_m: [-777.57, 149.59], to_m: [-731.4, 449.68], spacing_m: 35}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-5, line: {from_m: [-722.18, 461.75], to_m: [-518.1, 552.45], spacing_m: 35}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-6, line: {from_m: [-502.21, 554.8], to_m: [-226.49, 520.33], spacing_m: 35}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-7, line: {from_m: [-213.02, 523.91], to_m: [-80.02, 623.66], spacing_m: 35}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-8, line: {from_m: [-64.82, 627.94], to_m: [174.4, 605.15], spacing_m: 35}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-9, line: {from_m: [188.14, 597.65], to_m: [311.9, 440.13], spacing_m: 35}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-10, line: {from_m: [316.1, 425.01], to_m: [293.78, 246.49], spacing_m: 35}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-11, line: {from_m: [284.31, 235.2], to_m: [141.65, 191.31], spacing_m: 35}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-12, line: {from_m: [129.19, 183.35], to_m: [30.54, 73.74], spacing_m: 35}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-13, line: {from_m: [21.8, 60.91], to_m: [4.65, 26.62], spacing_m: 35}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}

device:
  name: waist IMU (simulated)
  mount: waist
  seed: 41
  rates_hz: {acc: 100, gyro: 100, mag: 100, pressure: 25, gnss: 1}
  gnss: {sigma_h_m: 2.0, sigma_v_m: 4.0, tau_s: 60, multipath_rate_per_h: 2}

routes:
  - name: loop
    speed_mps: 1.4
    points:
      - [0, 0]
      - [160, 0]
      - [160, 120]
      - [0, 120]
      - {p: [0, 20], pause_s: 10, gnss: false, label: loop-start}
      - [-182.25, 20]
      - [-364.5, -77.2]
      - [-631.8, -77.2]
      - [-777.6, 141.5]
      - [-729, 457.4]
      - [-510.3, 554.6]
      - [-218.7, 518.15]
      - [-72.9, 627.5]
      - [182.25, 603.2]
      - [315.9, 433.1]
      - [291.6, 238.7]
      - [133.65, 190.1]
      - [24.3, 68.6]
      - {p: [0, 20], label: loop-end}
