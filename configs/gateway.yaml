# roadest-can gateway configuration (roadest_can/gateway/config.py documents every key).
# Installed to /etc/roadest-can/gateway.yaml by `roadest-can install-systemd`; reloaded on SIGHUP.

bus:
  interface: socketcan        # python-can interface: socketcan on a vehicle, virtual in tests
  channel: vcan0              # can0 on a vehicle; --bus socketcan:can0 overrides
  fd: false                   # open the socket CAN FD capable
  receive: loop               # the loop reads the bus each tick; thread: a receive thread
  receive_queue: 8192         # loop: most frames read a tick; thread: frames it buffers
  reconnect_initial_s: 0.1    # backoff when the bus goes away, doubling up to:
  reconnect_max_s: 5.0

loop:
  rate_hz: 1000               # estimator loop; inputs may come slower (100 Hz works)
  stats_interval_s: 10        # one-line stats log
  timer_slack_ns: 1000        # the loop thread's timer slack (Linux default 50 us: late ticks)

outputs:
  # RoadEstimate and EstimatorStatus at their GenMsgCycleTime of dbc/roadest.dbc (10, 100 ms)
  converged_theta_std: 0.08          # status CONVERGING while theta_std is above

state:
  file: null                  # default $STATE_DIRECTORY/theta-state.json under systemd
  save_interval_s: 5

vehicle: null                 # vehicle parameter YAML; default configs/vehicle.yaml

estimator:                    # roadest_can/estimators/config.py (docs/estimators.md)
  kind: change_ekf            # the default: theta as an EKF state + road-change detector; pi_ekf = the paper's
  noise_variance: 0.1         # R of the wheel-speed measurement, (rad/s)^2; K_I from configs/ki_table.yaml
  # consistency: {gate_nis: 30, window_s: 1, nis_limit: 3, bias_limit: 50, hold_s: 5}
  #   chi-square gate of a wheel speed and the consistency monitor (docs/estimators.md, "Honest status")

inputs:                       # roadest_can/gateway/inputs.py
  signal_map: null            # another vehicle's DBC: see configs/signal_maps/
  freshness:
    timeout_factor: 10        # an input is stale after 10 of its periods (learned from traffic)
