# campus: three buildings of two floors each (floor 1 at 3.6 m), with steel
# columns through both floors, rebar in every slab, a workshop, a lab and a
# car park, joined by outdoor paths. GNSS is lost inside the outlines.
# Routes:
#   tour      outdoors -> building A (ground floor, stairs up, first floor,
#             stairs down) -> B (the same) -> C (the same) -> back outside;
#   survey-b  survey lanes on the first floor of building B.
# Hand-held phone (Android axes).
site:
  name: campus
  origin: {lat_deg: 46.52050, lon_deg: 6.56500, height_m: 395.0}
  date: 2026-10-14
  start_time_utc: "13:00:00"
  seed: 47
  floors:
    - {id: 0, name: ground, height_m: 0.0}
    - {id: 1, name: first, height_m: 3.6}
  buildings:
    - {name: A, outline_m: [[0, 0], [40, 0], [40, 25], [0, 25]]}
    - {name: B, outline_m: [[70, 10], [100, 10], [100, 40], [70, 40]]}
    - {name: C, outline_m: [[20, 60], [60, 60], [60, 85], [20, 85]]}

sources:
  dipole_cutoff_m: 20
  columns:
    - {name: A-frame, grid: {origin_m: [4, 4.5], spacing_m: [8, 8], count: [5, 3]}, base_m: -0.3,
       height_m: 7.6, volume_m3: 0.09, chi_axial: 60, remanent_std_Am2: 6}
    - {name: B-frame, grid: {origin_m: [74, 14.5], spacing_m: [7.5, 7.5], count: [4, 4]},
       base_m: -0.3, height_m: 7.6, volume_m3: 0.09, chi_axial: 60, remanent_std_Am2: 6}
    - {name: C-frame, grid: {origin_m: [24, 64.5], spacing_m: [8, 8], count: [5, 3]}, base_m: -0.3,
       height_m: 7.6, volume_m3: 0.09, chi_axial: 60, remanent_std_Am2: 6}
    # Lamp posts along the paths.
    - {name: path-lamps, positions_m: [[-6, -2], [10, -6], [30, -6], [50, 3], [62, 15], [60, 45],
                                       [45, 52], [25, 52], [5, 40]],
       height_m: 5, volume_m3: 0.025, chi_axial: 80, remanent_std_Am2: 2, dipole_spacing_m: 0.5,
       core_radius_m: 0.1}
  rebar:
    - {name: A-slab0, min_m: [0, 0], max_m: [40, 25], z_m: -0.1, cell_m: 2.0, remanent_std_Am2: 20, core_radius_m: 1.0}
    - {name: A-slab1, min_m: [0, 0], max_m: [40, 25], z_m: 3.5, cell_m: 2.0, remanent_std_Am2: 20, core_radius_m: 1.0}
    - {name: A-roof, min_m: [0, 0], max_m: [40, 25], z_m: 7.1, cell_m: 2.0, remanent_std_Am2: 20, core_radius_m: 1.0}
    - {name: B-slab0, min_m: [70, 10], max_m: [100, 40], z_m: -0.1, cell_m: 2.0, remanent_std_Am2: 20, core_radius_m: 1.0}
    - {name: B-slab1, min_m: [70, 10], max_m: [100, 40], z_m: 3.5, cell_m: 2.0, remanent_std_Am2: 20, core_radius_m: 1.0}
    - {name: B-roof, min_m: [70, 10], max_m: [100, 40], z_m: 7.1, cell_m: 2.0, remanent_std_Am2: 20, core_radius_m: 1.0}
    - {name: C-slab0, min_m: [20, 60], max_m: [60, 85], z_m: -0.1, cell_m: 2.0, remanent_std_Am2: 20, core_radius_m: 1.0}
    - {name: C-slab1, min_m: [20, 60], max_m: [60, 85], z_m: 3.5, cell_m: 2.0, remanent_std_Am2: 20, core_radius_m: 1.0}
    - {name: C-roof, min_m: [20, 60], max_m: [60, 85], z_m: 7.1, cell_m: 2.0, remanent_std_Am2: 20, core_radius_m: 1.0}
  dipoles:
    # Workshop machines on the ground floor of A, a lab magnet cabinet in C.
    - {name: A-lathe, position_m: [12, 20, 0.8], moment_Am2: [40, -25, -120], core_radius_m: 0.8}
    - {name: A-press, position_m: [30, 20, 1.0], moment_Am2: [-60, 30, -90], core_radius_m: 0.8}
    - {name: C-cabinet, position_m: [50, 80, 4.6], moment_Am2: [15, 20, -40], core_radius_m: 0.5}
    - {name: B-transformer, position_m: [98, 12, 0.8], moment_Am2: [80, 60, -150], core_radius_m: 0.8}
  dipole_rows:
    # Car park east of A.
    - {name: park-row-1, from_m: [45, -8, 0.6], to_m: [65, -8, 0.6], spacing_m: 2.6,
       probability: 0.7, moment_std_Am2: 60, core_radius_m: 1.0}
    - {name: park-row-2, from_m: [45, -14, 0.6], to_m: [65, -14, 0.6], spacing_m: 2.6,
       probability: 0.7, moment_std_Am2: 60, core_radius_m: 1.0}
  conductors:
    - {name: B-riser, points_m: [[71, 25, -3], [71, 25, 8]], current_A: 10, ac_amplitude_A: 8}
    - {name: A-tray, points_m: [[2, 12.5, 6.8], [38, 12.5, 6.8]], current_A: 8, ac_amplitude_A: 6}

device:
  name: phone (simulated)
  mount: handheld
  mount_offset_deg: {yaw: 0, pitch: 25, roll: 0}
  seed: 53
  rates_hz: {acc: 100, gyro: 100, mag: 50, pressure: 10, gnss: 1}
  gnss: {sigma_h_m: 3.0, sigma_v_m: 6.0, tau_s: 50, multipath_rate_per_h: 6, reacquire_s: 8}

routes:
  - name: tour
    speed_mps: 1.3
    points:
      - [-8, -4]
      - {p: [20, -3], label: A-door}
      - [20, 4]                        # inside A, ground floor
      - [36, 4]
      - [36, 9]                        # foot of the stairs
      - {p: [36, 16], floor: 1, label: A-stairs-top}
      - [36, 21]
      - [4, 21]
      - [4, 16]
      - {p: [4, 9], floor: 0, label: A-stairs-bottom}
      - [4, 4]
      - [20, 4]
      - {p: [20, -3], label: A-door-out}
      - [55, -3]
      - [66, 8]
      - {p: [72, 8], label: B-door}
      - [72, 12]                       # inside B
      - [98, 12]
      - [98, 20]
      - {p: [98, 28], floor: 1, label: B-stairs-top}
      - [98, 38]
      - [72, 38]
      - [72, 30]
      - {p: [72, 22], floor: 0, label: B-stairs-bottom}
      - [72, 12]
      - {p: [72, 8], label: B-door-out}
      - [66, 8]
      - [62, 48]
      - {p: [40, 58], label: C-door}
      - [40, 62]                       # inside C
      - [58, 62]
      - [58, 68]
      - {p: [58, 76], floor: 1, label: C-stairs-top}
      - [58, 83]
      - [22, 83]
      - [22, 77]
      - {p: [22, 69], floor: 0, label: C-stairs-bottom}
      - [22, 62]
      - [40, 62]
      - {p: [40, 58], label: C-door-out}
      - [10, 45]
      - [-8, 30]
      - [-8, -4]
  - name: survey-b
    start_offset_s: 1800
    floor: 1
    speed_mps: 1.0
    # 1.25 m from B's column rows (y = 14.5 + 7.5 k), not through them,
    # on both sides of each row, up to the lane at y = 38.25 beside the
    # tour's north corridor (y = 38; a bound of 38 had cut that lane off).
    lanes: {from_m: [72, 13.25], to_m: [98, 38.5], spacing_m: 2.5, along: east}
