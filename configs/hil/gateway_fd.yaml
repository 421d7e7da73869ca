# CAN FD variant of gateway_100hz.yaml (tests/vcan/test_hil_canfd.py, docs/hil.md): the socket is
# opened CAN FD capable (bus.fd) and RoadEstimate/EstimatorStatus go out as CAN FD frames with
# bit-rate switch (outputs.fd; same 8-byte payloads, the DBC layout is unchanged). The inputs stay
# classic frames, as the DBC declares them: an FD frame on an input id is rejected (fd_mismatch).
# The interface needs MTU 72 (`ip link set vcan0 mtu 72`; the test VM sets it).

bus:
  interface: socketcan
  channel: vcan0
  fd: true
  receive_queue: 8192
  reconnect_initial_s: 0.1
  reconnect_max_s: 1.0        # short: the link-down test wants the reopen within a second

loop:
  rate_hz: 100
  stats_interval_s: 2         # stats lines are what the fault tests read from the log
  startup_timeout_s: 30

outputs:
  converged_theta_std: 0.08
  fd: true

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
