"""The per-drone Kalman filter, on synthetic flights with realistic camera and altitude noise.

The camera sits 2.8 m above the floor; the drone flies a smooth figure around a point
0.9 m off-axis, so every ray is slanted. A detection is a precise bearing (2e-4 rad)
plus a noisy range (1.5 cm), at 120 Hz with ±2 ms jitter. Telemetry altitude arrives at
20 Hz, 50 ms stale, with a 5 cm bias and band-limited noise (σ 3 cm, τ 0.5 s), like the
simulator's sensor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pytest

from navlab.estimate.kalman import DroneEstimator, DroneState, EstimatorConfig
from navlab.estimate.measurement import CameraMeasurement, camera_measurement

CAMERA_M = np.array([0.0, 0.0, 2.8])
RANGE_SIGMA_M = 0.015
BEARING_SIGMA_RAD = 2e-4


def truth(t: float) -> np.ndarray:
    """Marker position of the synthetic flight at ``t``, m (accelerations up to ~1 m/s²)."""
    return np.array(
        [
            0.8 + 0.4 * math.sin(0.9 * t) + 0.15 * math.sin(2.3 * t + 1.0),
            0.5 + 0.3 * math.cos(0.7 * t) + 0.1 * math.sin(3.1 * t),
            1.0 + 0.2 * math.sin(0.5 * t) + 0.05 * math.sin(2.0 * t),
        ]
    )


def detect(p: np.ndarray, t: float, rng: np.random.Generator) -> CameraMeasurement:
    """A detection of the marker at ``p``: ray jittered by σ_b, range by σ_r."""
    d = p - CAMERA_M
    r = float(np.linalg.norm(d))
    b = d / r
    u = np.cross(b, [1.0, 0.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(b, u)
    b_meas = b + BEARING_SIGMA_RAD * (rng.normal() * u + rng.normal() * v)
    b_meas /= np.linalg.norm(b_meas)
    r_meas = r + RANGE_SIGMA_M * rng.normal()
    return camera_measurement(
        t,
        CAMERA_M + r_meas * b_meas,
        b_meas,
        r_meas,
        RANGE_SIGMA_M,
        bearing_sigma_rad=BEARING_SIGMA_RAD,
    )


@dataclass(frozen=True, slots=True)
class FlightResult:
    """Errors of one filtered flight, after the first seconds of convergence."""

    raw_error_m: np.ndarray  # (K,) 3D error of each raw detection
    filtered_error_m: np.ndarray  # (K,) 3D error of the estimate after that frame
    nees: np.ndarray  # (K,) normalised position error squared (3 dof)
    bias_m: np.ndarray  # (K,) bias estimate
    final: DroneState
    rejected: int
    min_eigenvalue: float


def fly(
    config: EstimatorConfig,
    *,
    seed: int,
    duration_s: float = 20.0,
    fps: float = 120.0,
    bias_m: float = 0.05,
    telemetry: bool = True,
    skip_s: float = 3.0,
) -> FlightResult:
    """Run the filter over the synthetic flight, events in arrival order."""
    rng = np.random.default_rng(seed)
    est = DroneEstimator(config, truth(0.0), 0.0)
    # Altitude samples measured every 50 ms, delivered 50 ms later; noise τ = 0.5 s.
    t_alt = np.arange(0.0, duration_s, 0.05)
    rho = math.exp(-0.05 / 0.5)
    noise = np.empty(t_alt.size)
    noise[0] = 0.03 * rng.normal()
    for k in range(1, t_alt.size):
        noise[k] = rho * noise[k - 1] + 0.03 * math.sqrt(1.0 - rho * rho) * rng.normal()
    k_alt = 0
    raw, filt, nees, bias = [], [], [], []
    rejected = 0
    min_eig = math.inf
    for k in range(int(duration_s * fps)):
        t = k / fps + rng.uniform(-0.002, 0.002)
        while telemetry and k_alt < t_alt.size and t_alt[k_alt] + 0.05 <= t:
            ta = float(t_alt[k_alt])
            est.update_altitude(ta, float(truth(ta)[2] + bias_m + noise[k_alt]))
            k_alt += 1
        p = truth(t)
        m = detect(p, t, rng)
        rejected += not est.update_camera(m)
        s = est.state()
        if t > skip_s:
            e = s.position_m - p
            raw.append(float(np.linalg.norm(m.position_m - p)))
            filt.append(float(np.linalg.norm(e)))
            nees.append(float(e @ np.linalg.solve(s.covariance[:3, :3], e)))
            bias.append(s.altitude_bias_m)
            if k % 50 == 0:
                np.testing.assert_array_equal(s.covariance, s.covariance.T)
                min_eig = min(min_eig, float(np.linalg.eigvalsh(s.covariance).min()))
    return FlightResult(
        np.array(raw),
        np.array(filt),
        np.array(nees),
        np.array(bias),
        est.state(),
        rejected,
        min_eig,
    )


@pytest.fixture(scope="module")
def flight() -> FlightResult:
    """One 20 s flight with the default configuration."""
    return fly(EstimatorConfig(), seed=1)


def test_fusion_beats_the_raw_camera(flight: FlightResult) -> None:
    """Mean 3D error of the estimate is well under half that of the raw detections."""
    raw = float(flight.raw_error_m.mean())
    filtered = float(flight.filtered_error_m.mean())
    assert raw == pytest.approx(0.012, abs=0.002)  # the simulated camera
    assert filtered < 0.5 * raw
    assert filtered < 0.006
    assert flight.rejected == 0


@pytest.mark.parametrize("seed", [2, 3])
def test_fusion_margin_holds_for_other_seeds(seed: int) -> None:
    """The margin is not luck of one noise draw (shorter flights)."""
    result = fly(EstimatorConfig(), seed=seed, duration_s=8.0)
    assert result.filtered_error_m.mean() < 0.5 * result.raw_error_m.mean()


def test_altitude_bias_converges() -> None:
    """The bias of the telemetry altitude is found to within 1 cm (true 5 cm, constant).

    The band-limited noise (3 cm, τ 0.5 s) limits any estimate to ≈ 3 cm/√T, so the
    modelled walk is set near the truth (constant bias) and the flight lasts 90 s
    (at 30 fps to keep the test short). Over ten seeds the final error is 4.5 mm RMS.
    """
    config = EstimatorConfig(altitude_bias_walk_m_sqrt_s=0.0005)
    result = fly(config, seed=1, duration_s=90.0, fps=30.0)
    sigma = math.sqrt(result.final.covariance[6, 6])
    assert result.final.altitude_bias_m == pytest.approx(0.05, abs=0.01)
    assert float(result.bias_m[-60:].mean()) == pytest.approx(0.05, abs=0.01)
    assert sigma < 0.008


def test_altitude_bias_with_the_default_walk(flight: FlightResult) -> None:
    """With the default 5 mm/√s walk the bias tracks within its own (≈ 1.2 cm) 2σ."""
    sigma = math.sqrt(flight.final.covariance[6, 6])
    assert 0.005 < sigma < 0.02
    assert abs(flight.final.altitude_bias_m - 0.05) < 2.0 * sigma
    assert np.abs(flight.bias_m[-1200:] - 0.05).max() < 0.025


def test_nees_is_roughly_consistent(flight: FlightResult) -> None:
    """Mean NEES of the 3D position is near 3 (loose bounds: the motion is not white)."""
    assert 1.5 < flight.nees.mean() < 5.0
    assert np.mean(flight.nees > 16.0) < 0.02


def test_covariance_stays_symmetric_positive_definite(flight: FlightResult) -> None:
    """Over the flight the covariance is exactly symmetric with positive eigenvalues."""
    assert flight.min_eigenvalue > 0.0
    np.testing.assert_array_equal(flight.final.covariance, flight.final.covariance.T)


def test_without_telemetry_the_camera_alone_still_works() -> None:
    """No altitude samples: the estimate stays accurate, the bias stays at its prior."""
    result = fly(EstimatorConfig(), seed=4, duration_s=6.0, telemetry=False)
    assert result.filtered_error_m.mean() < 0.5 * result.raw_error_m.mean()
    assert result.final.altitude_bias_m == 0.0
    assert math.sqrt(result.final.covariance[6, 6]) > 0.1


def test_known_height_pins_the_point_on_its_ray() -> None:
    """One slanted detection plus a precise, unbiased altitude gives x, y to millimetres."""
    config = EstimatorConfig(
        altitude_sigma_m=0.001,
        altitude_noise_tau_s=0.0,
        altitude_bias_sigma0_m=0.001,
        initial_position_sigma_m=0.2,
        altitude_reseed_after=0,
    )
    p = np.array([1.2, -0.8, 1.0])
    d = p - CAMERA_M
    r = float(np.linalg.norm(d))
    b = d / r
    range_error = 0.03  # 2σ along the ray
    m = camera_measurement(
        0.0, p + range_error * b, b, r + range_error, 0.015, bearing_sigma_rad=2e-4
    )
    est = DroneEstimator(config, p + np.array([0.05, 0.05, 0.05]), 0.0)
    assert est.update_camera(m)
    camera_only = float(np.linalg.norm(est.state().position_m[:2] - p[:2]))
    assert est.update_altitude(0.0, float(p[2]))
    s = est.state()
    assert camera_only > 0.015
    assert float(np.linalg.norm(s.position_m[:2] - p[:2])) < 0.003
    assert float(s.position_sigma_m[:2].max()) < 0.003


def test_coasting_grows_uncertainty_and_counts_time() -> None:
    """Marker lost: σ grows monotonically, since_camera_s counts, altitude bounds z."""
    est = DroneEstimator(EstimatorConfig(), truth(0.0), 0.0)
    rng = np.random.default_rng(7)
    for k in range(240):
        t = k / 120.0
        est.update_camera(detect(truth(t), t, rng))
        if k % 6 == 0:
            est.update_altitude(t, float(truth(t)[2]))
    t_lost = est.t_s
    assert est.state().since_camera_s == 0.0
    sigmas = []
    for k in range(1, 61):
        t = t_lost + 0.05 * k
        est.predict(t)
        est.update_altitude(t, float(truth(t)[2]))
        s = est.state()
        assert s.since_camera_s == pytest.approx(t - t_lost)
        sigmas.append(s.position_sigma_m)
    xy = np.array(sigmas)[:, :2]
    z = np.array(sigmas)[:, 2]
    assert np.all(np.diff(xy, axis=0) > 0.0)
    assert xy[-1].min() > 0.3  # three seconds of coasting
    # The altitude keeps z bounded (band-limited noise: ≈ 7 cm, not metres).
    assert z.max() < 0.1
    assert z[-1] < 1.2 * z[19]


def test_since_camera_is_infinite_before_the_first_fix() -> None:
    """Before any camera update the coasting time is inf; a reset restores that."""
    est = DroneEstimator(EstimatorConfig(), [0.0, 0.0, 0.0], 1.0)
    assert est.state().since_camera_s == math.inf
    rng = np.random.default_rng(0)
    assert est.update_camera(detect(np.array([0.0, 0.0, 0.0]), 1.01, rng))
    assert est.state().since_camera_s == 0.0
    est.reset([1.0, 1.0, 0.0], 2.0)
    s = est.state()
    assert s.since_camera_s == math.inf
    assert s.t_s == 2.0
    np.testing.assert_array_equal(s.position_m, [1.0, 1.0, 0.0])
    np.testing.assert_array_equal(s.velocity_m_s, np.zeros(3))


def test_outlier_is_gated_out() -> None:
    """A detection 1 m off (a reflection, a swapped marker) is rejected and changes nothing."""
    est = DroneEstimator(EstimatorConfig(), truth(0.0), 0.0)
    rng = np.random.default_rng(3)
    for k in range(120):
        est.update_camera(detect(truth(k / 120.0), k / 120.0, rng))
    before = est.state()
    t = 120 / 120.0
    bad = detect(truth(t) + np.array([1.0, 0.0, 0.0]), t, rng)
    assert not est.update_camera(bad)
    after = est.state()
    assert after.since_camera_s == pytest.approx(before.since_camera_s + (t - before.t_s))
    assert np.linalg.norm(after.position_m - truth(t)) < 0.02
    assert est.update_camera(detect(truth(t + 0.01), t + 0.01, rng))


def test_first_fix_far_from_the_initial_position_is_refused() -> None:
    """The gate also holds before the first fix: the initial σ says how far it may be."""
    est = DroneEstimator(EstimatorConfig(), [0.0, 0.0, 1.0], 0.0)
    rng = np.random.default_rng(0)
    assert not est.update_camera(detect(np.array([0.5, 0.0, 1.0]), 0.0, rng))
    assert est.update_camera(detect(np.array([0.05, 0.0, 1.0]), 0.0, rng))


def test_predicted_extrapolates_without_mutating() -> None:
    """predicted() moves p by v·dt (+ ½ a dt²), grows σ, and leaves the filter unchanged."""
    est = DroneEstimator(EstimatorConfig(), truth(0.0), 0.0)
    rng = np.random.default_rng(5)
    for k in range(360):
        est.update_camera(detect(truth(k / 120.0), k / 120.0, rng))
    now = est.state()
    ahead = est.predicted(now.t_s + 0.1)
    np.testing.assert_allclose(
        ahead.position_m, now.position_m + 0.1 * now.velocity_m_s, atol=1e-12
    )
    np.testing.assert_array_equal(ahead.velocity_m_s, now.velocity_m_s)
    assert np.all(ahead.position_sigma_m > now.position_sigma_m)
    assert ahead.t_s == now.t_s + 0.1
    assert ahead.since_camera_s == pytest.approx(0.1)
    accel = np.array([1.0, -2.0, 0.5])
    pushed = est.predicted(now.t_s + 0.1, accel)
    np.testing.assert_allclose(pushed.position_m - ahead.position_m, 0.5 * 0.01 * accel)
    np.testing.assert_allclose(pushed.velocity_m_s - ahead.velocity_m_s, 0.1 * accel)
    # The extrapolation is good: the true position 0.1 s later is near it.
    assert np.linalg.norm(ahead.position_m - truth(now.t_s + 0.1)) < 0.02
    after = est.state()
    assert after.t_s == now.t_s
    np.testing.assert_array_equal(after.position_m, now.position_m)
    np.testing.assert_array_equal(after.covariance, now.covariance)
    past = est.predicted(now.t_s - 1.0)
    np.testing.assert_array_equal(past.position_m, now.position_m)


def test_predict_with_known_acceleration() -> None:
    """A known acceleration input moves the state as ½ a t² from rest."""
    est = DroneEstimator(EstimatorConfig(), [0.0, 0.0, 1.0], 0.0)
    est.predict(0.5, [0.4, 0.0, 0.0])
    s = est.state()
    np.testing.assert_allclose(s.position_m, [0.05, 0.0, 1.0])
    np.testing.assert_allclose(s.velocity_m_s, [0.2, 0.0, 0.0])
    est.predict(0.4)  # earlier: no-op
    assert est.t_s == 0.5


def test_irregular_and_late_measurements() -> None:
    """Random frame gaps, and detections applied after newer telemetry, stay accurate."""
    rng = np.random.default_rng(11)
    est = DroneEstimator(EstimatorConfig(), truth(0.0), 0.0)
    t = 0.0
    errors, lagged = [], 0
    raw = []
    while t < 10.0:
        t += float(rng.uniform(0.002, 0.02))
        m = detect(truth(t), t, rng)
        if rng.random() < 0.3:
            # Telemetry stamped after the frame arrives first: the frame is then late.
            t_alt = t + float(rng.uniform(0.001, 0.03))
            est.update_altitude(t_alt, float(truth(t_alt)[2] + 0.05))
            lagged += 1
            assert est.t_s > m.t_s
        assert est.update_camera(m)
        if t > 2.0:
            s = est.predicted(t)  # at the filter time, which telemetry may have advanced
            errors.append(float(np.linalg.norm(s.position_m - truth(s.t_s))))
            raw.append(float(np.linalg.norm(m.position_m - truth(t))))
    assert lagged > 100
    assert float(np.mean(errors)) < 0.6 * float(np.mean(raw))
    # A detection older than max_lag_s is refused.
    assert not est.update_camera(detect(truth(t - 1.0), t - 1.0, rng))


def test_repeated_or_disabled_altitude_is_ignored() -> None:
    """The same telemetry sample fed twice counts once; use_altitude=False ignores it."""
    est = DroneEstimator(EstimatorConfig(), [0.0, 0.0, 1.0], 0.0)
    assert est.update_altitude(0.1, 1.02)
    assert not est.update_altitude(0.1, 1.02)
    off = DroneEstimator(EstimatorConfig(use_altitude=False), [0.0, 0.0, 1.0], 0.0)
    assert not off.update_altitude(0.1, 1.02)
    assert off.state().t_s == 0.0


def test_take_off_floor_above_the_arena_floor_reseeds_the_bias() -> None:
    """Taking off from a 0.5 m platform (telemetry reads 0 there) sets the bias to −0.5 m."""
    est = DroneEstimator(EstimatorConfig(), [0.3, 0.2, 0.5], 0.0)
    rng = np.random.default_rng(2)
    p = np.array([0.3, 0.2, 0.5])
    for k in range(1, 60):
        t = k / 120.0
        est.update_camera(detect(p, t, rng))
        if k % 6 == 0:
            assert est.update_altitude(t, 0.0)
    assert est.state().altitude_bias_m == pytest.approx(-0.5, abs=0.02)
    assert est.state().position_m[2] == pytest.approx(0.5, abs=0.01)


def test_altitude_jump_is_gated_then_reseeded() -> None:
    """A sudden 1 m step of the telemetry is refused, then adopted as a new bias."""
    config = EstimatorConfig(altitude_reseed_after=5)
    est = DroneEstimator(config, [0.0, 0.0, 1.0], 0.0)
    rng = np.random.default_rng(9)
    accepted = []
    for k in range(1, 600):
        t = k / 120.0
        est.update_camera(detect(np.array([0.0, 0.0, 1.0]), t, rng))
        if k % 6 == 0:
            alt = 1.0 if t < 2.5 else 2.0
            accepted.append((t, est.update_altitude(t, alt)))
    after_jump = [ok for t, ok in accepted if t >= 2.5]
    assert after_jump[:4] == [False] * 4
    assert all(after_jump[5:])
    assert est.state().altitude_bias_m == pytest.approx(1.0, abs=0.02)
    assert est.state().position_m[2] == pytest.approx(1.0, abs=0.01)


def test_range_sigma_scale_widens_only_the_range() -> None:
    """Scaling the range σ weakens the along-ray update and leaves the cross-ray one."""
    p = np.array([1.0, 0.5, 1.0])
    d = p - CAMERA_M
    b = d / np.linalg.norm(d)
    m = camera_measurement(0.0, p, b, float(np.linalg.norm(d)), 0.01, bearing_sigma_rad=2e-4)
    base = DroneEstimator(EstimatorConfig(), p, 0.0)
    wide = DroneEstimator(EstimatorConfig(range_sigma_scale=3.0), p, 0.0)
    assert base.update_camera(m)
    assert wide.update_camera(m)
    along_base = b @ base.state().covariance[:3, :3] @ b
    along_wide = b @ wide.state().covariance[:3, :3] @ b
    u = np.cross(b, [0.0, 0.0, 1.0])
    u /= np.linalg.norm(u)
    assert along_wide > 5.0 * along_base
    across_base = u @ base.state().covariance[:3, :3] @ u
    across_wide = u @ wide.state().covariance[:3, :3] @ u
    assert across_wide == pytest.approx(across_base, rel=1e-6)
    plain = CameraMeasurement(0.0, p, np.eye(3) * 1e-4)
    assert DroneEstimator(EstimatorConfig(range_sigma_scale=2.0), p, 0.0).update_camera(plain)


def _fields(name: str, value: object) -> dict[str, Any]:
    """Keyword arguments for :func:`dataclasses.replace` with one (bad) field."""
    return {name: value}


@pytest.mark.parametrize(
    "field",
    [
        "accel_sigma_xy_m_s2",
        "accel_sigma_z_m_s2",
        "range_sigma_scale",
        "altitude_sigma_m",
        "altitude_bias_sigma0_m",
        "initial_position_sigma_m",
        "initial_velocity_sigma_m_s",
        "gate_chi2",
    ],
)
def test_config_rejects_non_positive_fields(field: str) -> None:
    """Each positive field refuses 0, negatives and NaN, naming itself."""
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match=field):
            replace(EstimatorConfig(), **_fields(field, bad))


@pytest.mark.parametrize(
    ("field", "bad"),
    [
        ("altitude_noise_tau_s", -0.1),
        ("altitude_bias_walk_m_sqrt_s", math.inf),
        ("max_lag_s", -1.0),
        ("altitude_reseed_after", -1),
        ("altitude_reseed_after", 2.5),
        ("use_altitude", 1),
        ("gate_chi2", "16"),
    ],
)
def test_config_rejects_bad_values(field: str, bad: object) -> None:
    """Out-of-range or wrongly typed fields raise ValueError naming the field."""
    with pytest.raises(ValueError, match=field):
        replace(EstimatorConfig(), **_fields(field, bad))


def test_estimator_rejects_bad_arguments() -> None:
    """Bad positions, times and accelerations raise ValueError naming the argument."""
    with pytest.raises(ValueError, match="position_m"):
        DroneEstimator(EstimatorConfig(), [0.0, 0.0], 0.0)
    with pytest.raises(ValueError, match="t_s"):
        DroneEstimator(EstimatorConfig(), [0.0, 0.0, 0.0], math.nan)
    with pytest.raises(ValueError, match="config"):
        DroneEstimator(None, [0.0, 0.0, 0.0], 0.0)  # type: ignore[arg-type]
    est = DroneEstimator(EstimatorConfig(), [0.0, 0.0, 0.0], 0.0)
    with pytest.raises(ValueError, match="accel_m_s2"):
        est.predict(1.0, [0.0, 0.0])
    with pytest.raises(ValueError, match="accel_m_s2"):
        est.predicted(1.0, [0.0, math.nan, 0.0])
    with pytest.raises(ValueError, match="altitude_m"):
        est.update_altitude(1.0, math.inf)
    with pytest.raises(ValueError, match="t_s"):
        est.predict(math.inf)
