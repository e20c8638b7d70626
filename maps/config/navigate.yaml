# magmap navigate --config: every key with its default. Remove what you do
# not change; unknown keys are an error. Angles in degrees here (radians
# inside the code). See docs/navigation.md for what each one does.
attitude:
  tilt_gain_per_s: 0.5        # tilt correction gain (1/s)
  gravity_tau_s: 1.0          # low-pass of the specific force
  gate_acc_mps2: 1.0          # no tilt correction while | |g| - 9.81 | exceeds this
  bias_gain_per_s2: 0.01      # integral gain of the horizontal gyro-bias estimate (0: off)
  still_window_s: 0.0         # still blocks that set the horizontal gyro bias (0: off; try 1.0)
  still_gyro_max_deg_s: 1.72  # a still block: |gyro| below this ...
  still_acc_std_mps2: 0.15    # ... and the accelerometer norm's std below this ...
  still_tilt_change_max_deg: 0.1  # ... and its mean direction within this of the last block's
steps:
  cutoff_hz: 3.0              # low-pass of |a| before peak detection
  min_peak_mps2: 0.45         # peak above gravity
  min_swing_mps2: 0.6         # valley-to-peak
  min_interval_s: 0.3
  max_interval_s: 1.5         # longer: a new walk starts
  rhythm_min_steps: 3         # a candidate in the walk's rhythm (after this many intervals) ...
  rhythm_min_frac: 0.75       # ... at 0.75 to 1.5 x the median interval ...
  rhythm_max_frac: 1.5
  rhythm_min_peak_mps2: 0.0   # ... needs only this peak: the weak last step of a walk
step_length:
  model: linear               # linear (L = a + b f + c var) or weinberg (L = K (amax - amin)^1/4)
  a_m: 0.30
  b_m_per_hz: 0.25
  c_m_per_var: 0.0
  weinberg_k: 0.45
  backward_factor: 0.6        # backward steps: this times the model's length (gait studies: 0.6-0.7)
  side_factor: 0.5            # side steps (left/right; about half)
  stairs_run_per_rise: 1.75   # stairs: horizontal length = this x the barometer's rise over the step (0: off)
  stairs_min_vertical_speed_mps: 0.15  # ... for a step taken while the height changes this fast
  stairs_min_rise_m: 0.12     # ... and that rises this much (a riser is 0.15-0.19 m; a ramp less)
noise:
  gyro_arw_deg_sqrt_s: 0.2
  gyro_bias_rw_deg_s_sqrt_s: 0.00573   # 1e-4 rad/s/sqrt(s): a phone MEMS gyro warming (0.34 deg/s per sqrt(hour))
  step_scale_rw_per_sqrt_s: 0.0002
  compass_bias_rw_deg_sqrt_s: 0.029
  compass_bias_turn_uncalibrated_deg_sqrt_rad: 10.0  # ... and per radian turned, without a device profile's calibration ...
  compass_bias_turn_gnss_s: 10.0        # ... while GNSS fixes are fused (the last this recent): they learn it again
  step_length_sigma_frac: 0.05
  step_azimuth_sigma_deg: 1.7
  gnss_error_tau_s: 60.0      # correlation time of the GNSS error states (Gauss-Markov)
compass:
  sigma_deg: 2.9              # per window
  gate_chi2: 9.0              # innovation gate, 1 dof
  magnitude_tol_frac: 0.10    # | |m| - F_expected | / F_expected
  inclination_tol_deg: 5.7
  spread_max_deg: 4.0         # circular std of (compass - gyro) in a window
  change_max_deg: 3.4         # change of (compass - gyro) since the last accepted window ...
  change_rate_deg_per_s: 0.115  # ... plus this per second
  recovery_s: 60.0            # steady but rejected this long: fused again (inflated)
  adaptive_field: true        # also accept a steady local field (indoors), not only the model's
  local_field_tau_s: 20.0     # time constant of the running local |m| and inclination
  local_min_time_s: 10.0      # local field seen this long before it is trusted
  local_max_rel_std: 0.04     # ... and steady: relative std of |m| below this
  local_magnitude_tol_frac: 0.05  # | |m| - local |m| | / local |m|
  local_inclination_tol_deg: 3.4  # | inclination - local inclination |
  field_fit: true             # learn the device's residual horizontal field error (hard iron, tilt) online
  field_fit_block_s: 10.0     # one measurement of the fit per this much of accepted compass windows
  field_fit_drift_uT_sqrt_s: 0.015       # random walk of the device's field error (0.9 uT per sqrt(hour))
  field_fit_offset_drift_uT_sqrt_s: 0.003  # random walk of the local |h| offset from the expectation
  field_fit_block_sigma_uT: 0.2          # noise of one block's mean |h| (street disturbance, gait)
  field_fit_max_rel: 0.05     # bound of the error, fraction of the horizontal field
  field_fit_max_turn_deg: 5.7 # gyro turn over the attitude's settling time above this: the sample does not teach the fit
  field_fit_skip_standing: false  # true: samples taken standing (1.5 s or more after a step) do not teach the fit (docs/navigation.md)
gnss:
  min_sigma_m: 1.5
  sigma_scale: 0.66           # reported accuracy x scale = 1 sigma per axis (a 68 % radius / 1.51)
  max_accuracy_m: 50.0        # worse fixes are ignored
  gate_chi2: 13.8             # 2 dof, 99.9 %
  recover_after: 5            # consecutive rejections, then fused anyway
  jump_chi2: 13.8             # fixes <= jump_max_gap_s apart moving unlike the DR: a jump (multipath)
  jump_max_gap_s: 3.0         # 0: no jump test (the earlier rule)
  jump_hold_s: 30.0           # after a rejected jump, no forced fusion for this long (0: no jump test)
  azimuth_min_distance_m: 10.0
  azimuth_max_turn_deg: 6.9
  azimuth_sigma_inflation: 2.0
  correlated_var_frac: 0.8    # share of a fix's variance in the correlated error states
  decorrelate_after_s: 10.0   # an outage longer than this restarts the correlated error
  use_velocity: true          # Doppler speed (step scale) and course (azimuth) updates
  velocity_min_speed_mps: 0.8 # slower: the course is noise
  velocity_max_accuracy_m: 15.0  # worse fixes: their velocity is not used either
  velocity_max_turn_deg: 5.7  # gyro turn over the last second above this: not steady
  speed_sigma_mps: 0.15       # Doppler noise + gait swing of the velocity
  speed_rel_sigma: 0.04       # step-to-step length variation
  course_gait_sigma_deg: 5.7  # lateral sway of the device's velocity
baro:
  floor_height_m: 4.0
  floor_hysteresis_frac: 0.1
still:
  window_s: 1.0
  gyro_max_deg_s: 1.72
  acc_std_max_mps2: 0.15
device:
  mounting_offset_deg: 0.0    # walking direction minus the device's forward axis
init:
  sigma_pos_m: 3.0
  sigma_azimuth_deg: 20.0
  sigma_gyro_bias_deg_s: 0.57
  sigma_step_scale: 0.15
  sigma_compass_bias_deg: 8.6  # magnetometer not calibrated for this device
  sigma_compass_bias_calibrated_deg: 1.0  # with a device profile's magnetometer calibration
