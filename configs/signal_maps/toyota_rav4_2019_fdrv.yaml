# The 2019 Toyota RAV4 map (toyota_rav4_2019.yaml) plus the engine ECU's drive force, for the
# cars that send it: ENG2F41 0x77 FDRV (N at the wheels, 2 N, signed; Toyota sum checksum in
# ENG2F41S, the last byte). The shared recording has no ENG2F41; the four-wheel virtual ECU sends
# it (docs/carsim.md), and scripts/vehicle_calibration_sweep.py uses this map for the drive-force
# errors of issue 16 item 8.
dbc: ../../dbc/vehicles/toyota_nodsu_pt_generated.dbc
dbc_strict: false             # opendbc's generated file has overlapping signals in PCS_HUD
vehicle: compact_suv          # configs/vehicles/compact_suv.yaml (--vehicle overrides)

wheel_speeds:                 # WHEEL_SPEEDS 0xAA: 80 Hz on the car (about 31 Hz in the shared log)
  fl: {message: WHEEL_SPEEDS, signal: WHEEL_SPEED_FL, unit: km/h, fault_signal: WHEEL_SPEED_FL_FAULT,
       range: [-20, 300]}     # 0.01 km/h, offset -67.67: a wheel turning backwards reads < 0
  fr: {message: WHEEL_SPEEDS, signal: WHEEL_SPEED_FR, unit: km/h, fault_signal: WHEEL_SPEED_FR_FAULT,
       range: [-20, 300]}
  rl: {message: WHEEL_SPEEDS, signal: WHEEL_SPEED_RL, unit: km/h, fault_signal: WHEEL_SPEED_RL_FAULT,
       range: [-20, 300]}
  rr: {message: WHEEL_SPEEDS, signal: WHEEL_SPEED_RR, unit: km/h, fault_signal: WHEEL_SPEED_RR_FAULT,
       range: [-20, 300]}

accel_x:                      # KINEMATICS 0x24, 0.03589 m/s^2 steps; the DBC's [0|65535] is raw
  message: KINEMATICS
  signal: ACCEL_X
  unit: m/s^2
  range: [-15, 15]            # beyond this a passenger car's longitudinal acceleration is implausible

drive_force:                  # ENG2F41 0x77 FDRV: the force the engine puts at the wheels
  message: ENG2F41
  signal: FDRV
  unit: N
  checksum: {signal: ENG2F41S, algorithm: sum}

brake_pressed: {message: BRAKE_MODULE, signal: BRAKE_PRESSED, unit: bool}
brake_pressure:               # BRAKE_MODULE 0x226: unscaled 0..511
  message: BRAKE_MODULE
  signal: BRAKE_PRESSURE
  unit: raw
  gain: 1.0                   # raw counts as they are (no calibration of this signal is public)

vehicle_speed:                # SPEED 0xB4, Toyota's sum checksum in the last byte
  message: SPEED
  signal: SPEED
  unit: km/h
  checksum: {signal: CHECKSUM, algorithm: sum}
