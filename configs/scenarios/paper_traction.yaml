description: >-
  Paper theta profile (dry, wet at 2 s, wet -> snow 4-9 s, snow) under traction: +1.8 N m with a
  1 Hz sine, the car accelerating from 20 m/s.
duration_s: 12.0
rate_hz: 1000
noise_variance: 0.1
seed: 20030102
v0_m_s: 20.0
theta:
  start: 1.0
  changes:
    - {at_s: 2.0, to: 1.25}
    - {at_s: 4.0, to: 1.6667, over_s: 5.0, shape: smooth}
torque:
  start: 0.0
  changes:
    - {at_s: 0.0, to: 1.8, over_s: 0.2, shape: smooth}
  sine: {amplitude: 0.2, frequency_hz: 1.0, from_s: 0.2}
