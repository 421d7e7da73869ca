kind: car
description: >-
  The car HIL run on vcan (tests/vcan/test_hil_car.py) and the live benchmark in vehicle mode
  (benchmarks/vehicle_bench.py): compact SUV on dry asphalt (theta 1.0) for 12 s, its own inputs
  at 100 Hz (WHEEL_SPEEDS, KINEMATICS, BRAKE_MODULE, SPEED at the rate a real car's wheel-speed
  message runs), cruise, a firm acceleration and a firm brake: the excitation of a dry road that
  must never be reported as low friction. Short because the emulated VM simulates it first.
  No foreign traffic: on SocketCAN the gateway's kernel filter keeps it out (the foreign-flood
  HIL test shows that), and the VM's emulated CPU is better spent on the car.
vehicle: compact_suv
duration_s: 12.0
seed: 16006
v0_m_s: 16.667
road:
  along: distance
  theta: {start: 1.0}
bus:
  foreign_traffic: null
  wheel_speeds_hz: 100.0
  kinematics_hz: 100.0
  brake_module_hz: 100.0
  speed_hz: 50.0
  drive_force_hz: 50.0
  truth_hz: 100.0
driver:
  - {action: cruise, for_s: 2.0, speed_kmh: 60.0}
  - {action: accelerate, for_s: 3.0, accel_m_s2: 2.5}
  - {action: cruise, for_s: 2.0, speed_kmh: 85.0}
  - {action: brake, for_s: 3.0, decel_m_s2: 5.0}
  - {action: cruise, for_s: 2.0, speed_kmh: 50.0}
