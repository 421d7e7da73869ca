# Gateway config of the HIL tests in the emulated VM (tests/vcan/test_hil_*.py, docs/hil.md):
# configs/gateway.yaml with the loop at 100 Hz, because Python under qemu TCG runs 13-50x slower
# than natively and a 1 kHz loop would be all overruns there. Inputs come at 100 Hz
# (scenario paper_100hz or `roadest-can ecu --rate 100`), so a 100 Hz loop sees every frame.
# RoadEstimate keeps its 10 ms cycle; the state and status files are set per test
# (tests write a copy of this file with their tmp paths filled in).

bus:
  interface: socketcan
  channel: vcan0
  fd: false
  receive_queue: 8192
  reconnect_initial_s: 0.1
  reconnect_max_s: 1.0        # short: the link-down test wants the reopen within a second

loop:
  rate_hz: 100
  stats_interval_s: 2         # stats lines are what the fault tests read from the log
  startup_timeout_s: 30

outputs:
  converged_theta_std: 0.08

state:
  file: null
  save_interval_s: 1          # kill -9 loses at most 1 s of estimate
  status_interval_s: 1

vehicle: null

estimator:
  kind: change_ekf
  noise_variance: 0.1

inputs:
  signal_map: null
  freshness:
    timeout_factor: 10
