"""The straightforward pipeline a Python user would write for the gateway's job (replay baseline).

python-can ``can.LogReader`` -> cantools ``decode_message`` -> the PI-EKF's equations through
filterpy's ``ExtendedKalmanFilter`` (:class:`benchmarks.baselines.FilterpyPiEkf`) -> cantools
``encode_message`` of RoadEstimate every 10 ms -> ``can.Logger``. It does less than the product
(no E2E check, no counter or freshness supervision, no EstimatorStatus), so the ratio to it
understates what the product saves.
"""

from __future__ import annotations

from pathlib import Path

import can
import cantools

from benchmarks.baselines import FilterpyPiEkf
from benchmarks.estimator_step import build
from roadest_can.physics import lugre
from roadest_can.resources import dbc_path

ESTIMATE_PERIOD_S = 0.010


def run_pipeline(in_path: Path, out_path: Path) -> dict[str, float]:
    """Replay ``in_path``; returns frames in/out and the final theta."""
    db = cantools.database.load_file(str(dbc_path()))
    road = db.get_message_by_name("RoadEstimate")
    torque_id = db.get_message_by_name("WheelTorque").frame_id
    speed_id = db.get_message_by_name("WheelSpeed").frame_id
    pi = build("pi_ekf")
    ekf = FilterpyPiEkf(pi)  # type: ignore[arg-type]
    params = pi.params
    torque_nm: float | None = None
    running = False
    next_out: float | None = None
    frames_in = frames_out = 0
    counter = 0
    with can.Logger(str(out_path)) as logger:
        for msg in can.LogReader(str(in_path)):
            frames_in += 1
            t = msg.timestamp
            if msg.arbitration_id == torque_id:
                values = db.decode_message(msg.arbitration_id, msg.data, decode_choices=False)
                if running:
                    ekf.predict(max(t, ekf.t), torque_nm or 0.0)
                torque_nm = float(values["torque"])
            elif msg.arbitration_id == speed_id and torque_nm is not None:
                values = db.decode_message(msg.arbitration_id, msg.data, decode_choices=False)
                omega = float(values["omega"])
                if not running or t - ekf.t > 0.5:
                    ekf.reset(t, omega, theta=ekf.theta if running else None)
                    running = True
                else:
                    ekf.update(max(t, ekf.t), omega)
            if running:
                if next_out is None:
                    next_out = t
                if t >= next_out:
                    next_out += ESTIMATE_PERIOD_S
                    v, w, z = (float(q) for q in ekf.state)
                    force = lugre.tyre_force(v, w, z, ekf.theta, params)
                    slip = (params.r * w - v) / max(abs(v), abs(params.r * w), 1e-3)
                    values = {
                        "crc": 0, "counter": counter, "status": 0,
                        "theta": min(max(ekf.theta, 0.0), 8.0),
                        "mu_max": min(max(params.mu_max(ekf.theta), 0.0), 2.5),
                        "v_est": min(max(v, 0.0), 100.0),
                        "friction_force": min(max(force, -100.0), 100.0),
                        "slip": min(max(slip, -1.0), 1.0),
                    }  # fmt: skip
                    counter = (counter + 1) % 16
                    data = road.encode(values)
                    logger.on_message_received(
                        can.Message(timestamp=t, arbitration_id=road.frame_id,
                                    is_extended_id=False, data=data)
                    )  # fmt: skip
                    frames_out += 1
    return {"frames_in": frames_in, "frames_out": frames_out, "final_theta": ekf.theta}
