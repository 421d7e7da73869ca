# Issue 16 item 8's one-wheel calibration run: traction at 1.2 N m (1 kHz, R = 0.05), dry, a step
# to 1.6 (wet) at 4 s, back to 1.2 (wet) at 8 s. Used by scripts/calibration_sweep.py and
# tests/estimators/test_calibration_honesty.py with a torque signal that reads a few per cent off.
description: >-
  Traction at 1.2 N m with a 1 Hz, 0.1 N m sine from 20 m/s: dry (theta 1) for 0-4 s, wet
  (1.6) for 4-8 s, wet (1.2) after; 12 s.
duration_s: 12.0
rate_hz: 1000
noise_variance: 0.05
seed: 20261215
v0_m_s: 20.0
theta:
  start: 1.0
  changes:
    - {at_s: 4.0, to: 1.6}
    - {at_s: 8.0, to: 1.2}
torque:
  start: 0.0
  changes:
    - {at_s: 0.0, to: 1.2, over_s: 0.2, shape: smooth}
  sine: {amplitude: 0.1, frequency_hz: 1.0, from_s: 0.2}
