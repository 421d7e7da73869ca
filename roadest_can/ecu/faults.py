"""Fault injection of the virtual ECU: what a real bus does to frames, on purpose and seeded.

Applied to the input frames (WheelSpeed, WheelTorque) after they are encoded, from their own
random stream (so adding a fault does not change the measurement noise):

- ``drop_fraction``: the frame is not sent (the counter still advances: a lost frame);
- ``corrupt_crc_fraction``: byte 0 is damaged (the gate must reject it as a CRC mismatch);
- ``skip_counter_fraction``: the counter jumps by ``skip_by`` (re-protected with a valid CRC);
- ``repeat_counter_fraction``: the previous frame's counter is sent again (valid CRC);
- ``freeze_omega_from_s`` .. ``freeze_omega_until_s``: the wheel speed value sticks (a frozen
  sensor; counter and CRC stay valid: the gate cannot see it, the estimator must ride it out);
- ``foreign_load_fps``: frames of other ECUs (random 11-bit ids, 8 bytes) at this mean rate.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from roadest_can.errors import ConfigError
from roadest_can.protocol.e2e import COUNTER_MODULUS, default_data_id, protect


@dataclass(frozen=True)
class FaultConfig:
    drop_fraction: float = 0.0
    corrupt_crc_fraction: float = 0.0
    skip_counter_fraction: float = 0.0
    skip_by: int = 5
    repeat_counter_fraction: float = 0.0
    freeze_omega_from_s: float | None = None
    freeze_omega_until_s: float | None = None
    foreign_load_fps: float = 0.0
    seed: int = 20261213

    def __post_init__(self) -> None:
        for name in (
            "drop_fraction",
            "corrupt_crc_fraction",
            "skip_counter_fraction",
            "repeat_counter_fraction",
        ):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ConfigError("faults", name, "must be a fraction in [0, 1]")
        if self.foreign_load_fps < 0:
            raise ConfigError("faults", "foreign_load_fps", "must be >= 0")
        if not 1 <= self.skip_by < COUNTER_MODULUS:
            raise ConfigError("faults", "skip_by", f"must be in 1..{COUNTER_MODULUS - 1}")

    @property
    def any(self) -> bool:
        return self != FaultConfig(seed=self.seed)


@dataclass
class FaultCounts:
    dropped: int = 0
    corrupted_crc: int = 0
    skipped_counter: int = 0
    repeated_counter: int = 0
    frozen: int = 0
    foreign: int = 0


class FaultInjector:
    """Decides, frame by frame, what happens to an encoded input frame."""

    def __init__(self, config: FaultConfig) -> None:
        self.config = config
        self.counts = FaultCounts()
        self._rng = np.random.default_rng(config.seed)
        self._last_counter: dict[int, int] = {}

    def frozen(self, t_s: float) -> bool:
        c = self.config
        if c.freeze_omega_from_s is None or t_s < c.freeze_omega_from_s:
            return False
        return c.freeze_omega_until_s is None or t_s < c.freeze_omega_until_s

    def apply(self, frame_id: int, data: bytearray) -> bytearray | None:
        """The frame's bytes as sent, or ``None`` if it is dropped."""
        c = self.config
        counter = data[1] & 0x0F
        previous = self._last_counter.get(frame_id)
        self._last_counter[frame_id] = counter
        if c.drop_fraction and self._rng.random() < c.drop_fraction:
            self.counts.dropped += 1
            return None
        data_id = default_data_id(frame_id)
        if c.skip_counter_fraction and self._rng.random() < c.skip_counter_fraction:
            self.counts.skipped_counter += 1
            data = protect(data, (counter + c.skip_by) % COUNTER_MODULUS, data_id)
        elif (
            c.repeat_counter_fraction
            and previous is not None
            and self._rng.random() < c.repeat_counter_fraction
        ):
            self.counts.repeated_counter += 1
            data = protect(data, previous, data_id)
        if c.corrupt_crc_fraction and self._rng.random() < c.corrupt_crc_fraction:
            self.counts.corrupted_crc += 1
            data = bytearray(data)
            data[0] ^= 0x5A
        return data

    def foreign_frames(self, dt_s: float, exclude: set[int]) -> list[tuple[int, bytes]]:
        """Foreign ``(id, payload)`` pairs for an interval of ``dt_s`` (Poisson arrivals)."""
        if not self.config.foreign_load_fps:
            return []
        n = int(self._rng.poisson(self.config.foreign_load_fps * dt_s))
        frames = []
        for _ in range(n):
            frame_id = int(self._rng.integers(0x010, 0x7FF))
            if frame_id in exclude:
                frame_id = 0x7FF
            frames.append((frame_id, self._rng.bytes(8)))
        self.counts.foreign += n
        return frames
