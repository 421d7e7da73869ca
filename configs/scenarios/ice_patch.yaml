description: >-
  Dry road, a 3 s ice patch from 3 s to 6 s, dry again; braking at -1.2 N m with a 1 Hz sine.
duration_s: 10.0
rate_hz: 1000
noise_variance: 0.1
seed: 20030103
v0_m_s: 25.0
theta:
  start: 1.0
  changes:
    - {at_s: 3.0, to: 2.5}
    - {at_s: 6.0, to: 1.0}
torque:
  start: 0.0
  changes:
    - {at_s: 0.0, to: -1.2, over_s: 0.2, shape: smooth}
  sine: {amplitude: 0.15, frequency_hz: 1.0, from_s: 0.2}
