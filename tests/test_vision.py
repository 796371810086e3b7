"""The image-level camera, stage by stage, against OpenCV and closed forms; then the
component and its FMU."""
from __future__ import annotations

import math

import numpy as np
import pytest

from orthoglide import vision as V
from orthoglide.components import ImageCamera
from orthoglide.params import Params

cv2 = pytest.importorskip("cv2")

PATTERN = np.array([[0, 0, 0], [0.02, 0, 0], [0, 0.02, 0], [-0.02, -0.02, 0],
                    [0.02, 0.02, 0.01]])
K = np.array([[2000.0, 0.0, 179.5], [0.0, 2000.0, 179.5], [0.0, 0.0, 1.0]])


def _random_poses(n: int, seed: int = 3):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (V.rotation(*rng.uniform(-0.4, 0.4, 3)),
               np.array([*rng.uniform(-0.05, 0.05, 2), rng.uniform(0.6, 1.4)]))


def test_projection_agrees_with_opencv_with_distortion():
    """project() against cv2.projectPoints on random poses, radial distortion on."""
    k1, k2 = -0.08, 0.02
    worst = 0.0
    for R, T in _random_poses(100):
        ours = V.project(PATTERN @ R.T + T, K, k1, k2)
        rvec, _ = cv2.Rodrigues(R)
        theirs, _ = cv2.projectPoints(PATTERN, rvec, T, K, np.array([k1, k2, 0.0, 0.0]))
        worst = max(worst, float(np.max(np.abs(ours - theirs.reshape(-1, 2)))))
    assert worst < 1e-9                           # pixels


def test_undistort_inverts_the_distortion():
    rng = np.random.default_rng(0)
    uv = rng.uniform(0, 360, (200, 2))
    xy = V.undistort(uv, K, -0.08, 0.02)
    back = np.stack([K[0, 0] * V.distort(xy, -0.08, 0.02)[:, 0] + K[0, 2],
                     K[1, 1] * V.distort(xy, -0.08, 0.02)[:, 1] + K[1, 2]], axis=-1)
    assert np.max(np.abs(back - uv)) < 1e-9


def test_posit_gives_the_pose_opencv_gives_without_noise():
    """POSIT on exact projections of random poses: the truth, and cv2.solvePnP's answer
    (SQPnP then Levenberg-Marquardt), to well under a micron."""
    dist = np.array([-0.08, 0.02, 0.0, 0.0])
    worst_truth = worst_cv = worst_rot = 0.0
    for R, T in _random_poses(200):
        uv = V.project(PATTERN @ R.T + T, K, dist[0], dist[1])
        Rp, Tp, used = V.posit(PATTERN, V.undistort(uv, K, dist[0], dist[1]))
        assert used < 100
        ok, rvec, tvec = cv2.solvePnP(PATTERN, uv, K, dist, flags=cv2.SOLVEPNP_SQPNP)
        rvec, tvec = cv2.solvePnPRefineLM(PATTERN, uv, K, dist, rvec, tvec)
        worst_truth = max(worst_truth, float(np.max(np.abs(Tp - T))))
        worst_cv = max(worst_cv, float(np.max(np.abs(Tp - tvec.ravel()))))
        worst_rot = max(worst_rot, float(np.max(np.abs(Rp - cv2.Rodrigues(rvec)[0]))))
    assert worst_truth < 1e-9 and worst_cv < 1e-9        # m
    assert worst_rot < 1e-9


def test_posit_under_pixel_noise_is_within_twice_opencv_s_least_squares():
    """With 0.05 px of noise on the centroids, POSIT (not a least-squares estimator) errs
    by at most twice what OpenCV's reprojection least squares does, on every axis (over
    300 poses it measured 1.7 times across and 1.4 times along the optical axis), and
    the depth is the worst axis for both."""
    rng = np.random.default_rng(5)
    ours, theirs = [], []
    for R, T in _random_poses(300, seed=7):
        uv = V.project(PATTERN @ R.T + T, K) + 0.05 * rng.standard_normal((5, 2))
        _, Tp, _ = V.posit(PATTERN, V.undistort(uv, K))
        ok, rvec, tvec = cv2.solvePnP(PATTERN, uv, K, None, flags=cv2.SOLVEPNP_SQPNP)
        rvec, tvec = cv2.solvePnPRefineLM(PATTERN, uv, K, None, rvec, tvec)
        ours.append(Tp - T)
        theirs.append(tvec.ravel() - T)
    rms_ours = np.sqrt(np.mean(np.square(ours), axis=0))
    rms_theirs = np.sqrt(np.mean(np.square(theirs), axis=0))
    assert np.all(rms_ours < 2.0 * rms_theirs)
    assert np.argmax(rms_ours) == 2 and np.argmax(rms_theirs) == 2


def test_a_static_blob_centroid_is_within_a_hundredth_of_a_pixel():
    """The first-order moment of a sampled Gaussian spot (sigma 1.5 px, 11 px window,
    threshold above the background): the residual 'pixel locking' error is small."""
    rng = np.random.default_rng(1)
    centres = rng.uniform(100, 101, (50, 2))
    origins = V.windows(centres, 11)
    image = V.render(centres[None], origins, 11, 1.5, 200.0, 20.0)
    found, mass = V.centroids(image, origins, 40.0)
    assert np.all(mass > 0)
    assert np.max(np.abs(found - centres)) < 0.01


@pytest.mark.parametrize("speed", [400.0, 2000.0, 6000.0])
def test_motion_blur_puts_the_centroid_at_mid_exposure(speed):
    """A blob moving at constant speed v (px/s) during an exposure T: the centroid of the
    integrated trail is the position at mid-exposure, v T / 2 beyond the start (the
    closed form), here with 400 sub-samples, no noise, no threshold, a window holding the
    whole trail."""
    T = 0.5e-3
    start = np.array([[150.3, 120.7]])
    times = T * (np.arange(400) + 0.5) / 400
    paths = start[None] + np.stack([speed * times, 0.3 * speed * times], -1)[:, None, :]
    mid = start + np.array([speed, 0.3 * speed]) * T / 2
    origins = V.windows(mid, 41)
    image = V.render(paths, origins, 41, 1.5, 200.0, 0.0)
    found, _ = V.centroids(image, origins, 0.0)
    shift = found[0, 0] - start[0, 0]
    assert shift == pytest.approx(V.blur_centroid_shift(speed, T), abs=2e-3)
    assert np.max(np.abs(found - mid)) < 2e-3


def _camera(**params) -> ImageCamera:
    cam = ImageCamera()
    for k, v in params.items():
        setattr(cam, k, v)
    cam.x, cam.y, cam.z = Params().isotropic_pose
    return cam


def test_the_camera_at_rest_without_noise_measures_the_pose():
    cam = _camera(pixel_noise=0.0, bits=0)
    cam.initialize()
    for n in range(40):
        cam.step(n / 400, 1 / 400)
    err = np.array([cam.x_m, cam.y_m, cam.z_m]) - Params().isotropic_pose
    assert np.max(np.abs(err)) < 1e-6
    assert cam.frame == 40 and cam.lost == 0


def test_the_camera_measures_the_mid_exposure_pose_and_delivers_after_its_latency():
    """At constant speed, noise off: each measure is the pose at its mid-exposure stamp
    (to a few um: the pixel sampling), delivered latency after its trigger."""
    v, latency = 0.1, 0.005
    cam = _camera(pixel_noise=0.0, bits=0, latency=latency, exposure=0.001)
    x0 = cam.x
    cam.initialize()
    gaps, ages = [], []
    for n in range(160):
        now = (n + 1) / 400
        cam.x = x0 + v * now
        cam.step(n / 400, 1 / 400)
        if n > 10:
            gaps.append(cam.x_m - (x0 + v * cam.t_frame))
            trigger = cam.t_frame - 0.0005
            ages.append(now - trigger)
    assert np.max(np.abs(gaps)) < 5e-6
    # delivered at the first step end at or after trigger + latency, every frame
    assert min(ages) >= latency - 1e-12 and max(ages) < latency + 1 / 400
    assert cam.lost == 0


def test_a_pattern_leaving_the_region_of_interest_is_lost_not_guessed():
    cam = _camera(pixel_noise=0.0, bits=0)
    x0 = cam.x
    cam.initialize()
    for n in range(400):                       # 0.4 m/s for 1 s: 400 mm, out of view
        cam.x = x0 + 0.4 * (n + 1) / 400
        cam.step(n / 400, 1 / 400)
    assert cam.lost > 0
    assert cam.frame + cam.lost <= 400
    # the output holds the last measure, which was in view
    assert cam.x_m - x0 < 0.2


def test_calibration_error_is_a_static_bias():
    """A calibration error changes the measure by a constant (no noise: no spread)."""
    cam = _camera(pixel_noise=0.0, bits=0, calib_rotation=1e-3, calib_translation=1e-3,
                  seed=4)
    cam.initialize()
    errs = []
    for n in range(100):
        cam.step(n / 400, 1 / 400)
        errs.append(np.array([cam.x_m, cam.y_m, cam.z_m]) - Params().isotropic_pose)
    errs = np.array(errs[5:])
    assert np.linalg.norm(errs.mean(axis=0)) > 100e-6
    assert np.max(errs.std(axis=0)) < 1e-9


def test_the_camera_refuses_an_exposure_longer_than_its_latency():
    values = {v.name: v.start for v in ImageCamera.variables("parameter")}
    values.update(exposure=0.002, latency=0.001)
    assert [n for n, _ in ImageCamera.problems(values, 400.0)] == ["latency"]


def test_the_fmu_gives_the_component_s_numbers(fmu_dir, tmp_path):
    """The camera_image FMU behind a trajectory, against the same system in-process:
    identical recorded values."""
    from master.cosim import scenario
    from master.cosim.pipeline import simulate

    raw = {"stop_time": 0.5, "rate_hz": 400.0, "seed": 3,
           "components": {
               "trajectory": {"fmu": "trajectory", "parameters": {"shape": "circle",
                                                                  "size": 0.03}},
               "camera": {"fmu": "camera_image", "parameters": {"pixel_noise": 2.0,
                                                                "jitter": 0.001,
                                                                "latency": 0.003}}},
           "connections": ["trajectory.{x,y,z} -> camera.{x,y,z}"],
           "metrics": {"reference": "trajectory.{x,y,z}", "actual": "camera.{x_m,y_m,z_m}"}}
    sc = scenario.from_dict(raw, tmp_path / "camera.yaml")
    fmu = simulate(sc, "fmu", fmu_dir)
    ours = simulate(sc, "in-process")
    assert fmu.completed and ours.completed
    assert fmu.columns == ours.columns
    assert np.array_equal(fmu.data, ours.data)
    assert ours.column("camera.frame")[-1] > 150
    assert math.isfinite(float(ours.column("camera.x_m")[-1]))
