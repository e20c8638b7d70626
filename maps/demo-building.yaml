# demo-building: one floor of about 60 x 40 m (a steel-frame office and
# server building) with steel columns, rebar in the floor and ceiling slabs,
# a server room (racks, a cable tray, a UPS), a power riser and an elevator
# shaft. The `site` block is also read by `magmap demo`.
#
# Routes (magmap simulate writes one folder per route):
#   calibration the phone turned through many orientations on the lawn
#               30 m south-west of the building (no source within 45 m),
#               for the device calibration (`magmap demo` runs it first);
#   survey      lanes 2.5 m apart along east, checkpoints at every lane end;
#   navigation  a walk midway between survey lanes, where people walk: the
#               free lines between the lanes (y = 5.75, 8.25, 13.25, 20.75,
#               28.25), across the desk rows through cross-aisles, with a
#               pause, backward and side steps. (Until session 10 two legs
#               ran along desk rows, over steel no lane passes nearer than
#               1.25 m: docs/ARCHITECTURE.md, Map matching, session 9.)
# Coordinates: metres east/north/up of the site origin (the building's SW
# corner). Columns sit between survey lanes (y = 3.25 + 7.5 k, lanes at
# y = 2 + 2.5 k) so no lane runs through steel.
site:
  name: demo-building
  origin: {lat_deg: 46.51910, lon_deg: 6.56680, height_m: 400.0}   # EPFL, Lausanne
  date: 2026-06-01
  start_time_utc: "09:00:00"
  seed: 4
  floors:
    - {id: 0, name: ground, height_m: 0.0}
  buildings:
    - name: main
      outline_m: [[0, 0], [60, 0], [60, 40], [0, 40]]
  grid: {min_m: [-5, -5], max_m: [65, 45], spacing_m: 0.5, height_above_floor_m: 1.3}   # hand-held: 1.0 m waist + 0.3 m lever

sources:
  dipole_cutoff_m: 20
  dipole_taper_m: 4
  columns:
    # HEB 300 columns: 149 cm^2 of steel over 3.5 m.
    - name: frame
      grid: {origin_m: [6, 3.25], spacing_m: [9, 7.5], count: [6, 5]}
      base_m: -0.3
      height_m: 3.8
      volume_m3: 0.057
      chi_axial: 60
      chi_transverse: 2
      remanent_std_Am2: 20          # shared by the column
      piece_remanent_std_Am2: 15    # per 0.25 m piece (welds, joints)
    # Elevator shaft: four heavy corner posts running through the floors.
    - name: elevator-shaft
      positions_m: [[57.2, 15.2], [59.8, 15.2], [57.2, 17.8], [59.8, 17.8]]
      base_m: -4
      height_m: 11
      volume_m3: 0.12
      chi_axial: 80
      remanent_std_Am2: 30
      piece_remanent_std_Am2: 8
  rebar:
    # 2 m cells: a slab 1.4 m below the device cannot show finer detail (the
    # field of sources at depth d loses wavelengths below ~2 pi d / 3 as
    # exp(-2 pi d / wavelength)); 30 A m^2 of random remanence per 4 m^2.
    - {name: floor-slab, min_m: [0, 0], max_m: [60, 40], z_m: -0.1, cell_m: 2.0,
       steel_m3_per_m2: 0.0113, chi_in_plane: 30, chi_normal: 2, remanent_std_Am2: 30,
       core_radius_m: 1.0}
    - {name: ceiling-slab, min_m: [0, 0], max_m: [60, 40], z_m: 3.4, cell_m: 2.0,
       steel_m3_per_m2: 0.0113, chi_in_plane: 30, chi_normal: 2, remanent_std_Am2: 30,
       core_radius_m: 1.0}
  dipoles:
    - {name: elevator-counterweight, position_m: [58.5, 16.5, 1.5], moment_Am2: [10, -20, -200],
       core_radius_m: 0.6}
    - {name: elevator-cabin, position_m: [58.5, 16.5, 1.2], moment_Am2: [5, 5, -80],
       core_radius_m: 1.0}
    - {name: ups, position_m: [57.5, 9.0, 0.8], moment_Am2: [30, 40, -60], core_radius_m: 0.5}
    - {name: safe, position_m: [8, 38.5, 0.6], moment_Am2: [-20, 15, -60], core_radius_m: 0.4}
    # Office equipment next to the lanes (1.25 m from the nearest lane).
    - {name: vending-machine, position_m: [28.5, 38.25, 0.9], moment_Am2: [50, -40, -110],
       core_radius_m: 0.6}
    - {name: copier, position_m: [16.5, 25.75, 0.6], moment_Am2: [-25, 20, -45], core_radius_m: 0.5}
    - {name: fire-door, position_m: [1.0, 18.25, 1.1], moment_Am2: [30, 10, -35], core_radius_m: 0.6}
  dipole_rows:
    # Server racks (remanent steel cabinets), two rows between survey lanes.
    - {name: racks-a, from_m: [42, 5.75, 1.0], to_m: [54, 5.75, 1.0], spacing_m: 0.8,
       probability: 1.0, moment_std_Am2: 8, core_radius_m: 0.4}
    - {name: racks-b, from_m: [42, 8.25, 1.0], to_m: [54, 8.25, 1.0], spacing_m: 0.8,
       probability: 1.0, moment_std_Am2: 8, core_radius_m: 0.4}
    # Steel desks and drawer pedestals, in rows between the survey lanes
    # (y = 3.25 + 2.5 k), half the places taken, about every 1.6 m.
    # Cross-aisles where the navigation route crosses a row, no desk within
    # 1.5 m of it: desks-1 at x = 10.5 and 19.5, desks-2 at x = 19.5 and 46.5.
    - {name: desks-1a, from_m: [2, 15.75, 0.6], to_m: [8.4, 15.75, 0.6], spacing_m: 1.6,
       probability: 0.5, moment_std_Am2: 25, core_radius_m: 0.4}
    - {name: desks-1b, from_m: [13.2, 15.75, 0.6], to_m: [18.0, 15.75, 0.6], spacing_m: 1.6,
       probability: 0.5, moment_std_Am2: 25, core_radius_m: 0.4}
    - {name: desks-1c, from_m: [21.2, 15.75, 0.6], to_m: [56, 15.75, 0.6], spacing_m: 1.6,
       probability: 0.5, moment_std_Am2: 25, core_radius_m: 0.4}
    - {name: desks-2a, from_m: [2, 23.25, 0.6], to_m: [18.0, 23.25, 0.6], spacing_m: 1.6,
       probability: 0.5, moment_std_Am2: 25, core_radius_m: 0.4}
    - {name: desks-2b, from_m: [21.2, 23.25, 0.6], to_m: [43.6, 23.25, 0.6], spacing_m: 1.6,
       probability: 0.5, moment_std_Am2: 25, core_radius_m: 0.4}
    - {name: desks-2c, from_m: [48.4, 23.25, 0.6], to_m: [56, 23.25, 0.6], spacing_m: 1.6,
       probability: 0.5, moment_std_Am2: 25, core_radius_m: 0.4}
    - {name: desks-3, from_m: [2, 30.75, 0.6], to_m: [56, 30.75, 0.6], spacing_m: 1.6,
       probability: 0.5, moment_std_Am2: 25, core_radius_m: 0.4}
    - {name: cabinets, from_m: [2, 35.75, 0.7], to_m: [56, 35.75, 0.7], spacing_m: 2.4,
       probability: 0.6, moment_std_Am2: 40, core_radius_m: 0.4}
    # Radiators under the windows.
    - {name: radiators-south, from_m: [2, 0.4, 0.5], to_m: [58, 0.4, 0.5], spacing_m: 4,
       probability: 0.8, moment_std_Am2: 3, core_radius_m: 0.3}
    - {name: radiators-north, from_m: [2, 39.6, 0.5], to_m: [58, 39.6, 0.5], spacing_m: 4,
       probability: 0.8, moment_std_Am2: 3, core_radius_m: 0.3}
  conductors:
    # Cable tray over the racks: net unbalanced DC-equivalent and 50 Hz parts.
    - {name: server-tray, points_m: [[40, 7, 2.8], [56, 7, 2.8], [56, 12, 2.8]],
       current_A: 20, ac_amplitude_A: 8, ac_frequency_hz: 50}
    # Floor trunking with power cables, 5 cm under the floor.
    - {name: floor-trunking, points_m: [[2, 18.25, -0.05], [56, 18.25, -0.05]], current_A: 3,
       ac_amplitude_A: 6}
    # Vertical power riser through the slabs.
    - {name: riser, points_m: [[39, 13.25, -4], [39, 13.25, 8]], current_A: 12,
       ac_amplitude_A: 5}

device:
  name: phone (simulated)
  mount: handheld            # Android axes: x right, y forward (top), z out of the screen
  mount_offset_deg: {yaw: 0, pitch: 30, roll: 0}
  seed: 17
  rates_hz: {acc: 100, gyro: 100, mag: 100, pressure: 25, gnss: 1}
  mag: {noise_std_uT: 0.3, hard_iron_uT: [12.0, -25.0, 40.0], hard_iron_std_uT: 0,
        soft_iron: [[1.03, 0.02, -0.01], [0.02, 0.97, 0.015], [-0.01, 0.015, 1.01]],
        scale_std: 0, misalignment_std_deg: 0, quantum_uT: 0.15}

routes:
  - name: calibration
    type: rotations
    position_m: [-25, -25]
    initial_azimuth_deg: 0
    start_still_s: 10
    end_still_s: 10
    steps:
      - {axis: z, angle_deg: 360, duration_s: 8, pause_s: 2}     # flat, a full turn
      - {axis: x, angle_deg: 360, duration_s: 8, pause_s: 2}     # tumble top over
      - {axis: y, angle_deg: 360, duration_s: 8, pause_s: 2}     # roll over the long side
      - {axis: x, angle_deg: 90, duration_s: 2, pause_s: 1}      # stand it up
      - {axis: y, angle_deg: 360, duration_s: 8, pause_s: 2}     # turn it upright
      - {axis: x, angle_deg: -90, duration_s: 2, pause_s: 1}
      - {axis: [1, 1, 0], angle_deg: 360, duration_s: 8, pause_s: 2}
      - {axis: [1, 0, 1], angle_deg: 360, duration_s: 8, pause_s: 2}
      - {axis: [0, 1, 1], angle_deg: -360, duration_s: 8, pause_s: 2}
      - {axis: y, angle_deg: 180, duration_s: 4, pause_s: 1}     # face down
      - {axis: z, angle_deg: 360, duration_s: 8, pause_s: 2}
      - {axis: y, angle_deg: -180, duration_s: 4, pause_s: 1}
      - {axis: z, angle_deg: 720, duration_s: 12, pause_s: 2}    # two slow flat turns
  - name: survey
    speed_mps: 1.0
    lanes: {from_m: [2, 2], to_m: [56, 37], spacing_m: 2.5, along: east}
  - name: navigation
    start_offset_s: 3600
    speed_mps: 1.3
    points:
      - [3, 5.75]
      - [37.5, 5.75]
      - [37.5, 13.25]
      - [19.5, 13.25]
      - [19.5, 28.25]
      - [46.5, 28.25]
      - {p: [46.5, 23.25], pause_s: 5, mode: backward, speed_mps: 0.6}
      - {p: [46.5, 20.75], mode: left, speed_mps: 0.5}
      - {p: [43.5, 20.75], mode: forward, speed_mps: 1.3}
      - [10.5, 20.75]
      - [10.5, 8.25]
      - [3, 8.25]
