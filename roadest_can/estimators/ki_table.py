"""The tuned K_I-versus-R table (``configs/ki_table.yaml``, written by ``roadest-can tune``).

File format (YAML mapping)::

    estimator: pi_ekf          # the estimator kind that was tuned
    scenario: paper            # scenario name the ISE was measured on
    rate_hz: 1000.0            # sample rate of the tuning runs
    seeds: [0, 1, 2, 3, 4]     # noise seeds averaged (common random numbers)
    command: roadest-can tune ...
    k_i_unit: ...              # what K_I means (copied from the estimator's documentation)
    points:                    # ascending R; K_I minimises the mean ISE of theta at that R
      - {R: 0.001, K_I: 0.0123, ise_theta: 0.0456}

:meth:`KiTable.k_i_for` interpolates ``log K_I`` linearly in ``log R`` and holds the end values
outside the tuned range (extrapolating a fitted optimum is not safe).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from roadest_can.errors import ConfigError, InvalidInputError
from roadest_can.yamlfile import load_yaml


@dataclass(frozen=True)
class KiPoint:
    R: float  #: (rad/s)^2, measurement noise variance of omega
    K_I: float  #: the tuned integral gain
    ise_theta: float  #: s, mean ISE of theta at that gain


@dataclass(frozen=True)
class KiTable:
    estimator: str
    scenario: str
    rate_hz: float
    seeds: tuple[int, ...]
    command: str
    k_i_unit: str
    points: tuple[KiPoint, ...]

    def __post_init__(self) -> None:
        if not self.points:
            raise InvalidInputError("K_I table: no points")
        rs = [p.R for p in self.points]
        if any(b <= a for a, b in zip(rs, rs[1:], strict=False)):
            raise InvalidInputError("K_I table: R must be strictly ascending")
        for p in self.points:
            for name in ("R", "K_I"):
                value = getattr(p, name)
                if not (math.isfinite(value) and value > 0):
                    raise InvalidInputError(f"K_I table: {name} = {value!r} must be finite and > 0")

    def k_i_for(self, noise_variance: float) -> float:
        """K_I for measurement noise variance ``noise_variance`` (module doc)."""
        if not (math.isfinite(noise_variance) and noise_variance > 0):
            raise InvalidInputError(f"noise variance {noise_variance!r} must be finite and > 0")
        rs = [p.R for p in self.points]
        if noise_variance <= rs[0]:
            return self.points[0].K_I
        if noise_variance >= rs[-1]:
            return self.points[-1].K_I
        i = bisect.bisect_right(rs, noise_variance)
        a, b = self.points[i - 1], self.points[i]
        w = math.log(noise_variance / a.R) / math.log(b.R / a.R)
        return math.exp((1.0 - w) * math.log(a.K_I) + w * math.log(b.K_I))

    def as_mapping(self) -> dict[str, Any]:
        return {
            "estimator": self.estimator,
            "scenario": self.scenario,
            "rate_hz": float(self.rate_hz),
            "seeds": list(self.seeds),
            "command": self.command,
            "k_i_unit": self.k_i_unit,
            "points": [
                {"R": float(p.R), "K_I": float(p.K_I), "ise_theta": float(p.ise_theta)}
                for p in self.points
            ],
        }

    @classmethod
    def from_mapping(cls, mapping: Any, source: object = "K_I table") -> KiTable:
        if not isinstance(mapping, dict):
            raise ConfigError(source, "<top level>", "expected a mapping")
        missing = {"estimator", "scenario", "rate_hz", "seeds", "command", "k_i_unit", "points"}
        missing -= set(mapping)
        if missing:
            raise ConfigError(source, sorted(missing)[0], "missing")
        raw_points = mapping["points"]
        if not isinstance(raw_points, list) or not raw_points:
            raise ConfigError(source, "points", "expected a non-empty list")
        points = []
        for i, raw in enumerate(raw_points):
            if not isinstance(raw, dict) or not {"R", "K_I", "ise_theta"} <= set(raw):
                raise ConfigError(
                    source, f"points[{i}]", "expected a mapping with R, K_I, ise_theta"
                )
            try:
                points.append(KiPoint(float(raw["R"]), float(raw["K_I"]), float(raw["ise_theta"])))
            except (TypeError, ValueError):
                raise ConfigError(
                    source, f"points[{i}]", "R, K_I, ise_theta must be numbers"
                ) from None
        try:
            return cls(
                estimator=str(mapping["estimator"]),
                scenario=str(mapping["scenario"]),
                rate_hz=float(mapping["rate_hz"]),
                seeds=tuple(int(s) for s in mapping["seeds"]),
                command=str(mapping["command"]),
                k_i_unit=str(mapping["k_i_unit"]),
                points=tuple(points),
            )
        except (TypeError, ValueError, InvalidInputError) as exc:
            raise ConfigError(source, "points", str(exc)) from None


def write_ki_table(table: KiTable, path: str | Path) -> None:
    """Write ``table`` as YAML with a comment header saying how it was made."""
    header = (
        "# K_I against the omega measurement noise variance R (eq. (20) of Matusko et al. 2003):\n"
        "# each K_I minimises the mean ISE of theta over the seeds below.\n"
        f"# Generated by `{table.command}`; do not edit by hand.\n"
    )
    text = yaml.safe_dump(table.as_mapping(), sort_keys=False, default_flow_style=None, width=1000)
    Path(path).write_text(header + text)


def load_ki_table(path: str | Path) -> KiTable:
    path = Path(path)
    mapping = load_yaml(path)
    return KiTable.from_mapping(mapping, path)
