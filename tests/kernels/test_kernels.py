"""Each kernel (roadest_can/kernels/) against an independent reference: the model's equations in
numpy, the propagation and the Joseph update as matrix products, the unpacker against cantools and
the candump parser against python-can's reader. The kernels run compiled in a compiled build and
interpreted otherwise; the same references hold for both."""

from __future__ import annotations

import dataclasses
import io
import math
import random
from pathlib import Path

import can
import cantools
import numpy as np
import pytest

from roadest_can.canlog import format_line
from roadest_can.frame import Frame
from roadest_can.kernels import lugre
from roadest_can.kernels.candump import LogStats, iter_candump, parse_line
from roadest_can.kernels.covariance import (
    is_covariance,
    is_covariance4,
    joseph_omega_update3,
    joseph_omega_update4,
    sym4_to_rows,
    sym_to_rows,
)
from roadest_can.kernels.propagate import STIFF_LIMIT, propagate, propagate_augmented
from roadest_can.kernels.unpack import FieldUnpacker
from roadest_can.physics.params import VehicleParams, load_vehicle_params
from roadest_can.protocol.layout import compile_values
from roadest_can.resources import data_root

P = load_vehicle_params()
RNG_SEED = 12


def _points(rng: np.random.Generator, n: int, p: VehicleParams) -> list[tuple[float, ...]]:
    """(v, omega, z, u, theta): braking, traction, near standstill and zero slip."""
    out = []
    for k in range(n):
        v = float(rng.uniform(0.0, 40.0)) if k % 5 else float(rng.uniform(0.0, 0.05))
        omega = float(v / p.r + rng.normal(0.0, 5.0)) if k % 7 else v / p.r
        z = float(rng.normal(0.0, 5e-3))
        out.append((v, omega, z, float(rng.uniform(-3.0, 3.0)), float(rng.uniform(0.5, 3.0))))
    return out


def _reference_f(x: np.ndarray, u: float, theta: float, p: VehicleParams) -> np.ndarray:
    """Eq. (3)-(7) with the smoothed |.|, straight from the module doc of physics.lugre."""
    v, omega, z = x
    vr = p.r * omega - v
    a = np.sqrt(vr**2 + p.abs_eps_m_s**2)
    w = np.sqrt(omega**2 + p.abs_eps_rad_s**2)
    g = p.mu_c + (p.mu_s - p.mu_c) * np.exp(-np.sqrt(a / p.v_s))
    c = theta * p.sigma0 * a / g + p.kappa * p.r * w / p.L
    zdot = vr - c * z
    force = p.Fn * (p.sigma0 * z + p.sigma1 * zdot + p.sigma2 * vr)
    wheel = force if p.sigma2_in_wheel_row else force - p.Fn * p.sigma2 * vr
    return np.array([force / p.m, (u - p.r * wheel - p.sigma_omega * omega) / p.J, zdot])


@pytest.mark.parametrize("in_wheel_row", [False, True])
def test_lugre_kernel_equals_the_equations(in_wheel_row: bool) -> None:
    p = dataclasses.replace(P, sigma2_in_wheel_row=in_wheel_row, sigma_omega=0.01)
    k = lugre.LugreConstants(p)
    for v, omega, z, u, theta in _points(np.random.default_rng(RNG_SEED), 300, p):
        lin = lugre.linearise(v, omega, z, u, theta, k)
        expected = _reference_f(np.array([v, omega, z]), u, theta, p)
        np.testing.assert_allclose(lin.f, expected, rtol=1e-11, atol=1e-12)
        assert lugre.derivatives(v, omega, z, u, theta, k) == lin.f  # one model, bit for bit
        assert lin.force_n == pytest.approx(lin.f0 * p.m, rel=1e-13, abs=1e-12)


def test_lugre_kernel_jacobians_equal_finite_differences() -> None:
    """Central differences of the numpy reference (the kernel's own f is not used here)."""
    k = lugre.LugreConstants(P)
    for v, omega, z, u, theta in _points(np.random.default_rng(RNG_SEED + 1), 100, P):
        if abs(P.r * omega - v) < 1e-2:
            continue  # inside the smoothing band the differences need a step below its width
        lin = lugre.linearise(v, omega, z, u, theta, k)
        x = np.array([v, omega, z])
        steps = np.array([1e-6, 1e-6 / P.r, 1e-9])
        jac = np.empty((3, 3))
        for j in range(3):
            dx = np.zeros(3)
            dx[j] = steps[j]
            hi, lo = _reference_f(x + dx, u, theta, P), _reference_f(x - dx, u, theta, P)
            jac[:, j] = (hi - lo) / (2 * steps[j])
        dtheta = (_reference_f(x, u, theta + 1e-7, P) - _reference_f(x, u, theta - 1e-7, P)) / 2e-7
        scale = np.abs(jac).max(axis=1, keepdims=True) + 1e-9
        np.testing.assert_allclose(np.array(lin.dfdx) / scale, jac / scale, atol=1e-5)
        np.testing.assert_allclose(lin.dfdtheta, dtheta, rtol=1e-5, atol=1e-7)


def _numpy_propagation(
    x: tuple[float, float, float],
    Pa: np.ndarray,
    u: float,
    theta: float,
    dt: float,
    q: np.ndarray,
    max_substep_s: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The substep loop of kernels.propagate as matrices on the augmented (x, theta) system:
    returns x, the joint covariance and W = dx/dtheta (W from an identity theta block)."""
    k = lugre.LugreConstants(P)
    v, w, z = x
    W = np.zeros(3)
    remaining = dt
    while remaining > 0.0:
        lin = lugre.linearise(v, w, z, u, theta, k)
        A, G, f = np.array(lin.dfdx), np.array(lin.dfdtheta), np.array(lin.f)
        if u < 0.0 and w <= 0.0 and f[1] <= 0.0:  # brake lock
            w = 0.0
            A[1, :] = 0.0
            G[1] = f[1] = 0.0
        stiff = float(np.max(np.abs(np.diag(A))))
        h = min(remaining, max_substep_s)
        if h * stiff > STIFF_LIMIT:
            h = STIFF_LIMIT / stiff
        remaining = remaining - h if remaining - h >= 1e-12 else 0.0
        B = h * np.eye(3) + 0.5 * h * h * A
        v, w, z = (np.array([v, w, z]) + B @ f).tolist()
        if u < 0.0 and w < 0.0:
            w, G[1] = 0.0, 0.0
        F = np.eye(4)
        F[:3, :3] = np.eye(3) + A @ B
        F[:3, 3] = B @ G
        Pa = F @ Pa @ F.T + q * h
        W = F[:3, :3] @ W + F[:3, 3]
    return np.array([v, w, z]), Pa, W


def _random_covariance(rng: np.random.Generator, n: int) -> np.ndarray:
    scales = np.array([0.5, 0.1, 1e-4, 0.02])[:n]
    m = rng.normal(size=(n, n)) * 0.3 + np.eye(n)
    return np.diag(np.sqrt(scales)) @ (m @ m.T) @ np.diag(np.sqrt(scales))


@pytest.mark.parametrize("case", ["braking", "traction", "locked", "100 Hz"])
def test_propagation_kernel_equals_the_matrix_form(case: str) -> None:
    rng = np.random.default_rng(RNG_SEED + 2)
    x, u, dt = {
        "braking": ((25.0, 98.0, -0.01), -1.8, 1e-3),
        "traction": ((20.0, 81.0, 0.008), 2.5, 1e-3),
        "locked": ((3.0, 0.0, -0.02), -30.0, 1e-3),
        "100 Hz": ((25.0, 98.0, -0.01), -1.8, 1e-2),
    }[case]
    q = np.diag([1e-6, 1e-4, 1e-10, 3e-3])
    Pa = _random_covariance(rng, 4)
    sym4 = tuple(float(Pa[i, j]) for i in range(4) for j in range(i, 4))
    k = lugre.LugreConstants(P)
    xk, P4, _ = propagate_augmented(x, sym4, u, 1.2, dt, (1e-6, 1e-4, 1e-10), 3e-3, k, 1e-3)  # type: ignore[arg-type]
    x_ref, P_ref, _ = _numpy_propagation(x, Pa, u, 1.2, dt, q, 1e-3)
    np.testing.assert_allclose(xk, x_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(sym4_to_rows(P4), P_ref, rtol=1e-9, atol=1e-15)
    # the 3-state form: P of x given theta (no theta block) and the sensitivity W
    P3 = Pa[:3, :3]
    sym3 = tuple(float(P3[i, j]) for i in range(3) for j in range(i, 3))
    x3, Pk, Wk, _ = propagate(x, sym3, (0.0, 0.0, 0.0), u, 1.2, dt, (1e-6, 1e-4, 1e-10), k, 1e-3)  # type: ignore[arg-type]
    P0 = np.zeros((4, 4))
    P0[:3, :3] = P3
    _, P3_ref, W_ref = _numpy_propagation(x, P0, u, 1.2, dt, np.diag([1e-6, 1e-4, 1e-10, 0]), 1e-3)
    np.testing.assert_allclose(x3, x_ref, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(sym_to_rows(Pk), P3_ref[:3, :3], rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(Wk, W_ref, rtol=1e-9, atol=1e-15)
    if case == "locked":
        assert xk[1] == 0.0 and x3[1] == 0.0  # the brake holds the wheel


@pytest.mark.parametrize("n", [3, 4])
def test_joseph_kernel_equals_the_matrix_form(n: int) -> None:
    rng = np.random.default_rng(RNG_SEED + 3)
    for trial in range(50):
        Pm = _random_covariance(rng, n)
        sym = tuple(float(Pm[i, j]) for i in range(n) for j in range(i, n))
        R = float(rng.uniform(1e-3, 1.0))
        S = float(Pm[1, 1]) + R
        K = Pm[:, 1] / S
        if trial % 2:  # a "consider" gain: the last entry replaced
            K[-1] = float(rng.normal(0.0, 0.1))
        H = np.zeros((1, n))
        H[0, 1] = 1.0
        IKH = np.eye(n) - np.outer(K, H)
        expected = IKH @ Pm @ IKH.T + R * np.outer(K, K)
        if n == 3:
            got = sym_to_rows(joseph_omega_update3(sym, S, tuple(K)))  # type: ignore[arg-type]
        else:
            got = sym4_to_rows(joseph_omega_update4(sym, S, tuple(K)))  # type: ignore[arg-type]
        np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-16)


def test_covariance_checks_agree_with_eigenvalues() -> None:
    rng = np.random.default_rng(RNG_SEED + 4)
    for n, check in ((3, is_covariance), (4, is_covariance4)):
        for trial in range(200):
            Pm = _random_covariance(rng, n)
            if trial % 2:  # an indefinite matrix: one eigenvalue pushed below zero
                vals, vecs = np.linalg.eigh(Pm)
                vals[trial % n] = -abs(vals[trial % n]) - 1e-3 * vals.max()
                Pm = vecs @ np.diag(vals) @ vecs.T
                Pm = 0.5 * (Pm + Pm.T)
            sym = tuple(float(Pm[i, j]) for i in range(n) for j in range(i, n))
            assert check(sym) is bool(np.linalg.eigvalsh(Pm).min() > 0), Pm  # type: ignore[arg-type]
        nan = (math.nan,) + (1.0,) * (5 if n == 3 else 9)
        assert check(nan) is False  # type: ignore[arg-type]


def test_unpacker_kernel_equals_cantools_on_every_simple_message() -> None:
    dbcs = sorted((data_root() / "dbc").rglob("*.dbc"))
    checked = 0
    for path in dbcs:
        db = cantools.database.load_file(str(path), strict=False)
        for message in db.messages:
            names = [s.name for s in message.signals]
            values = compile_values(message, names)
            if values is None:
                continue  # a layout the unpacker does not take: cantools decodes it
            assert isinstance(values, FieldUnpacker)
            rng = random.Random(message.frame_id)
            for _ in range(200):
                payload = rng.randbytes(message.length)
                ref = message.decode(payload, decode_choices=False)
                assert isinstance(ref, dict)
                assert values(payload) == tuple(ref[name] for name in names), (path, message.name)
            checked += 1
    assert checked >= 5


def _log_lines(rng: random.Random) -> list[str]:
    frames = []
    for k in range(400):
        kind = k % 8
        data = rng.randbytes(rng.randint(0, 8))
        t = 1_700_000_000.0 + k * 1e-3
        if kind == 5:
            frames.append(Frame(t, rng.randrange(1 << 29), data, is_extended_id=True))
        elif kind == 6:
            frames.append(
                Frame(t, 0x123, rng.randbytes(12), is_fd=True, bitrate_switch=bool(k % 3))
            )
        elif kind == 7:
            frames.append(Frame(t, 0x100, b"", is_remote_frame=True, dlc=4))
        else:
            frames.append(Frame(t, rng.randrange(0x800), data))
    return [format_line(frame, "vcan0") for frame in frames]


def test_candump_kernel_equals_python_can(tmp_path: Path) -> None:
    lines = _log_lines(random.Random(RNG_SEED))
    path = tmp_path / "mixed.log"
    path.write_text("".join(lines))
    ours = list(iter_candump(io.StringIO("".join(lines))))
    with can.CanutilsLogReader(str(path)) as reader:
        theirs = list(reader)
    assert len(ours) == len(theirs) == len(lines)
    for mine, ref in zip(ours, theirs, strict=True):
        assert mine.timestamp == ref.timestamp
        assert (mine.arbitration_id, mine.dlc) == (ref.arbitration_id, ref.dlc)
        if not mine.is_remote_frame:  # a remote frame carries no data (python-can: b"")
            assert bytes(mine.data) == bytes(ref.data)
        assert (mine.is_extended_id, mine.is_fd, mine.is_remote_frame) == (
            ref.is_extended_id, ref.is_fd, ref.is_remote_frame,
        )  # fmt: skip
        assert mine.bitrate_switch == ref.bitrate_switch
        assert mine == parse_line(format_line(mine, "vcan0"))
    stats = LogStats()
    wanted = list(iter_candump(io.StringIO("".join(lines)), ids={0x100}, stats=stats))
    assert all(f.arbitration_id == 0x100 or f.is_extended_id or f.is_fd for f in wanted)
    assert len(wanted) + stats.skipped == len(lines)
