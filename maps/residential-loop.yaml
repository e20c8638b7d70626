# residential-loop: a loop of about 1.8 km on the pavements of a residential
# quarter, with ordinary street disturbance (parked cars, lamp posts,
# manhole covers, a buried power cable) and two GNSS outages: an underpass
# (60 m) and an arcade (60 m); the classic design's second test. Waist IMU.
site:
  name: residential-loop
  origin: {lat_deg: 46.53050, lon_deg: 6.65550, height_m: 560.0}
  date: 2026-04-20
  start_time_utc: "10:15:00"
  seed: 23
  floors:
    - {id: 0, name: street, height_m: 0.0}

sources:
  dipole_cutoff_m: 20
  dipole_rows:
    # Parked cars along the kerb (2.4 m from the walker), half the places taken.
    - {name: cars-0, from_m: [6, -2.4, 0.6], to_m: [244, -2.4, 0.6], spacing_m: 5.5, probability: 0.55, moment_std_Am2: 60, core_radius_m: 1.0}
    - {name: cars-1, from_m: [247.6, -6, 0.6], to_m: [247.6, -34, 0.6], spacing_m: 5.5, probability: 0.55, moment_std_Am2: 60, core_radius_m: 1.0}
    - {name: cars-2, from_m: [256, -42.4, 0.6], to_m: [304, -42.4, 0.6], spacing_m: 5.5, probability: 0.55, moment_std_Am2: 60, core_radius_m: 1.0}
    - {name: cars-3, from_m: [316, -42.4, 0.6], to_m: [644, -42.4, 0.6], spacing_m: 5.5, probability: 0.55, moment_std_Am2: 60, core_radius_m: 1.0}
    - {name: cars-4, from_m: [652.4, -34, 0.6], to_m: [652.4, 114, 0.6], spacing_m: 5.5, probability: 0.55, moment_std_Am2: 60, core_radius_m: 1.0}
    - {name: cars-5, from_m: [653.78, 125.24, 0.6], to_m: [670.87, 193.6, 0.6], spacing_m: 5.5, probability: 0.55, moment_std_Am2: 60, core_radius_m: 1.0}
    - {name: cars-6, from_m: [664.67, 203.65, 0.6], to_m: [386.38, 266.03, 0.6], spacing_m: 5.5, probability: 0.55, moment_std_Am2: 60, core_radius_m: 1.0}
    - {name: cars-7, from_m: [374, 267.4, 0.6], to_m: [246, 267.4, 0.6], spacing_m: 5.5, probability: 0.55, moment_std_Am2: 60, core_radius_m: 1.0}
    - {name: cars-8, from_m: [234, 267.4, 0.6], to_m: [106, 267.4, 0.6], spacing_m: 5.5, probability: 0.55, moment_std_Am2: 60, core_radius_m: 1.0}
    - {name: cars-9, from_m: [94.25, 262.05, 0.6], to_m: [2.13, 156.1, 0.6], spacing_m: 5.5, probability: 0.55, moment_std_Am2: 60, core_radius_m: 1.0}
    - {name: cars-10, from_m: [-2.4, 144, 0.6], to_m: [-2.4, 6, 0.6], spacing_m: 5.5, probability: 0.55, moment_std_Am2: 60, core_radius_m: 1.0}
    # Manhole covers and valve boxes in the carriageway.
    - {name: manholes-0, from_m: [6, -5.5, -0.1], to_m: [244, -5.5, -0.1], spacing_m: 45, probability: 0.8, moment_std_Am2: 4, core_radius_m: 0.4}
    - {name: manholes-1, from_m: [244.5, -6, -0.1], to_m: [244.5, -34, -0.1], spacing_m: 45, probability: 0.8, moment_std_Am2: 4, core_radius_m: 0.4}
    - {name: manholes-2, from_m: [256, -45.5, -0.1], to_m: [304, -45.5, -0.1], spacing_m: 45, probability: 0.8, moment_std_Am2: 4, core_radius_m: 0.4}
    - {name: manholes-3, from_m: [316, -45.5, -0.1], to_m: [644, -45.5, -0.1], spacing_m: 45, probability: 0.8, moment_std_Am2: 4, core_radius_m: 0.4}
    - {name: manholes-4, from_m: [655.5, -34, -0.1], to_m: [655.5, 114, -0.1], spacing_m: 45, probability: 0.8, moment_std_Am2: 4, core_radius_m: 0.4}
    - {name: manholes-5, from_m: [656.79, 124.49, -0.1], to_m: [673.88, 192.85, -0.1], spacing_m: 45, probability: 0.8, moment_std_Am2: 4, core_radius_m: 0.4}
    - {name: manholes-6, from_m: [665.35, 206.68, -0.1], to_m: [387.06, 269.05, -0.1], spacing_m: 45, probability: 0.8, moment_std_Am2: 4, core_radius_m: 0.4}
    - {name: manholes-7, from_m: [374, 270.5, -0.1], to_m: [246, 270.5, -0.1], spacing_m: 45, probability: 0.8, moment_std_Am2: 4, core_radius_m: 0.4}
    - {name: manholes-8, from_m: [234, 270.5, -0.1], to_m: [106, 270.5, -0.1], spacing_m: 45, probability: 0.8, moment_std_Am2: 4, core_radius_m: 0.4}
    - {name: manholes-9, from_m: [91.91, 264.08, -0.1], to_m: [-0.21, 158.14, -0.1], spacing_m: 45, probability: 0.8, moment_std_Am2: 4, core_radius_m: 0.4}
    - {name: manholes-10, from_m: [-5.5, 144, -0.1], to_m: [-5.5, 6, -0.1], spacing_m: 45, probability: 0.8, moment_std_Am2: 4, core_radius_m: 0.4}
  columns:
    # Steel lamp posts at the kerb (0.9 m from the walker), one every 30 m.
    - {name: lamps-0, line: {from_m: [6, -0.9], to_m: [244, -0.9], spacing_m: 30}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-1, line: {from_m: [249.1, -6], to_m: [249.1, -34], spacing_m: 30}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-2, line: {from_m: [256, -40.9], to_m: [304, -40.9], spacing_m: 30}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-3, line: {from_m: [316, -40.9], to_m: [644, -40.9], spacing_m: 30}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-4, line: {from_m: [650.9, -34], to_m: [650.9, 114], spacing_m: 30}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-5, line: {from_m: [652.33, 125.6], to_m: [669.42, 193.96], spacing_m: 30}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-6, line: {from_m: [664.34, 202.19], to_m: [386.05, 264.57], spacing_m: 30}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-7, line: {from_m: [374, 265.9], to_m: [246, 265.9], spacing_m: 30}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-8, line: {from_m: [234, 265.9], to_m: [106, 265.9], spacing_m: 30}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-9, line: {from_m: [95.38, 261.06], to_m: [3.26, 155.12], spacing_m: 30}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
    - {name: lamps-10, line: {from_m: [-0.9, 144], to_m: [-0.9, 6], spacing_m: 30}, height_m: 6, volume_m3: 0.03, chi_axial: 80, remanent_std_Am2: 3, dipole_spacing_m: 0.5, core_radius_m: 0.1}
  conductors:
    # Low-voltage distribution cable under the pavement of the first street.
    - {name: lv-cable, points_m: [[0, -1.5, -0.7], [250, -1.5, -0.7], [250, -41.5, -0.7]],
       current_A: 15, ac_amplitude_A: 20}

device:
  name: waist IMU (simulated)
  mount: waist
  seed: 31
  rates_hz: {acc: 100, gyro: 100, mag: 100, pressure: 25, gnss: 1}
  gnss: {sigma_h_m: 3.0, sigma_v_m: 6.0, tau_s: 45, multipath_rate_per_h: 8,
         multipath_sigma_m: 10, reacquire_s: 6}

routes:
  - name: loop
    speed_mps: 1.35
    closed: true
    points:
      - [0, 0]
      - [250, 0]
      - [250, -40]
      - [310, -40]
      - {p: [420, -40], gnss: false, label: underpass-in}
      - {p: [480, -40], gnss: true, label: underpass-out}
      - [650, -40]
      - [650, 120]
      - {p: [670, 200], pause_s: 20, label: crossing}
      - [380, 265]
      - {p: [240, 265], gnss: false, label: arcade-in}
      - {p: [180, 265], gnss: true, label: arcade-out}
      - [100, 265]
      - [0, 150]
