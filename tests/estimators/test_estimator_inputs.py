"""Bad numbers are rejected with a clear error and change nothing; snapshot/restore round trip."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from roadest_can.errors import ConfigError, InvalidInputError
from roadest_can.estimators.base import Estimator
from roadest_can.estimators.config import KINDS, EstimatorConfig, make_estimator
from roadest_can.physics.params import load_vehicle_params

P = load_vehicle_params()


def _make(kind: str) -> Estimator:
    cfg = EstimatorConfig.from_mapping({"kind": kind, "K_I": 0.01})
    est = make_estimator(cfg, P)
    est.reset(0.0, 120.0)
    for k in range(1, 60):  # braking for 60 ms
        est.predict(k * 1e-3, -1.5)
        est.update(k * 1e-3, 120.0 - 0.01 * k)
    return est


@pytest.mark.parametrize("kind", KINDS)
def test_is_an_estimator(kind):
    est = _make(kind)
    assert isinstance(est, Estimator)
    assert est.state == tuple(est.x.tolist())  # the array-free accessor of the gateway core
    assert all(type(q) is float for q in est.state)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize(
    "call",
    [
        ("predict", (math.nan, -1.0), "finite"),
        ("predict", (0.1, math.inf), "finite"),
        ("predict", (0.01, -1.0), "before"),  # dt < 0
        ("update", (0.1, math.nan), "finite"),
        ("update", (-math.inf, 100.0), "finite"),
        ("update", (0.0, 100.0), "before"),
        # not a number: the estimator's own error, or, compiled (mypyc), the TypeError of the
        # float parameter, raised before the method runs
        ("update", (0.1, "fast"), "number|float object expected"),
    ],
)
def test_bad_numbers_raise_and_change_nothing(kind, call):
    est = _make(kind)
    before = json.dumps(est.snapshot())
    method, args, words = call
    with pytest.raises((InvalidInputError, TypeError), match=words) as raised:
        getattr(est, method)(*args)
    assert raised.type is InvalidInputError or "float object expected" in str(raised.value)
    assert json.dumps(est.snapshot()) == before


@pytest.mark.parametrize("kind", KINDS)
def test_snapshot_restore_round_trip(kind):
    est = _make(kind)
    snap = json.loads(json.dumps(est.snapshot()))  # JSON-serialisable
    assert snap["kind"] == kind
    twin = make_estimator(EstimatorConfig.from_mapping({"kind": kind, "K_I": 0.01}), P)
    twin.restore(snap)
    for e in (est, twin):
        e.predict(0.07, -1.5)
        e.update(0.07, 119.3)
    np.testing.assert_allclose(twin.x, est.x, rtol=1e-12)
    np.testing.assert_allclose(twin.P, est.P, rtol=1e-12, atol=1e-18)
    assert twin.theta == pytest.approx(est.theta, rel=1e-12)


@pytest.mark.parametrize("kind", KINDS)
def test_restore_rejects_bad_snapshots(kind):
    est = _make(kind)
    snap = est.snapshot()
    with pytest.raises(InvalidInputError, match="kind"):
        est.restore(dict(snap, kind="other"))
    with pytest.raises(InvalidInputError, match="x"):
        est.restore(dict(snap, x=[1.0, math.nan, 0.0]))
    with pytest.raises(InvalidInputError, match="theta"):
        est.restore(dict(snap, theta=99.0))
    assert est.snapshot() == snap


def test_pi_ekf_restore_rejects_non_psd_covariance():
    est = _make("pi_ekf")
    snap = est.snapshot()
    with pytest.raises(InvalidInputError, match="positive"):
        est.restore(dict(snap, P=[[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]))


@pytest.mark.parametrize(
    "mapping, key",
    [
        ({"kind": "ukf"}, "kind"),
        ({"sensitivity": "sometimes"}, "sensitivity"),
        ({"K_I": -1.0}, "K_I"),
        ({"theta_bounds": [4.0, 0.3]}, "theta_bounds"),
        ({"q_c": [1e-6, 1e-4]}, "q_c"),
        ({"noise_variance": "high"}, "noise_variance"),
        ({"passivity": {"gamma": 0.0}}, "passivity.gamma"),
        ({"K_l": 0.1}, "K_l"),
    ],
)
def test_config_errors_name_the_key(mapping, key):
    with pytest.raises(ConfigError) as info:
        EstimatorConfig.from_mapping(mapping, "est.yaml")
    assert info.value.item == key and info.value.source == "est.yaml"


def test_divergence_is_caught_counted_and_reset():
    est = _make("pi_ekf")
    est._P = (1.0, 5.0, 0.0, 1.0, 0.0, 1.0)  # not PSD: as if numerics had broken
    est.predict(0.07, -1.5)
    assert est.divergence_resets == 1
    assert np.all(np.isfinite(est.x)) and np.all(np.linalg.eigvalsh(est.P) > 0)
