"""The image-level camera's physics: what the paper's visual measure does to each frame.

The paper's set-up (Sec. IV): a global-shutter camera read through a region of interest at
400 Hz; a pattern of blobs on the platform, each tracked by the first-order moment of the
grey levels in a small window around it; the pose from DeMenthon's algorithm. This module
holds each stage as a function of arrays, so that the camera component
(:class:`orthoglide.components.ImageCamera`) stays thin and the tests can check each stage
against its closed form or against OpenCV:

1. :func:`project`: a calibrated pinhole with radial distortion (k1, k2) and the camera's
   pose relative to the machine (:func:`look_at`);
2. :func:`render`: each blob, a Gaussian spot, integrated over the exposure (motion blur,
   by sub-samples of its path), on a background, with pixel noise and grey-level
   quantisation, only in each blob's tracking window (vectorised over blobs and samples);
3. :func:`centroids`: the first-order moment of the grey levels above a threshold in each
   window (a blob that left its window is lost or pulled to the window's edge);
4. :func:`undistort` and :func:`posit`: normalised image coordinates, then DeMenthon and
   Davis's POSIT (1995) for the pattern's rotation and translation in the camera frame.
"""
from __future__ import annotations

import math

import numpy as np


# -- geometry ---------------------------------------------------------------------------------
def look_at(eye: np.ndarray, target: np.ndarray, up: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The camera's pose as (R, t) with X_camera = R @ X_machine + t: optical axis (camera
    z) from ``eye`` towards ``target``, image y down, image x = y cross z."""
    eye, target, up = (np.asarray(a, dtype=float) for a in (eye, target, up))
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    R = np.vstack([x, y, z])
    return R, -R @ eye


def rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    """The rotation of a small calibration error: Rz(rz) Ry(ry) Rx(rx), radians."""
    cx, sx, cy, sy, cz, sz = (math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry),
                              math.cos(rz), math.sin(rz))
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


def distort(xy: np.ndarray, k1: float, k2: float) -> np.ndarray:
    """Normalised coordinates (..., 2) through the radial distortion 1 + k1 r^2 + k2 r^4."""
    r2 = np.sum(xy * xy, axis=-1, keepdims=True)
    return xy * (1.0 + k1 * r2 + k2 * r2 * r2)


def project(points_c: np.ndarray, K: np.ndarray, k1: float = 0.0, k2: float = 0.0) -> np.ndarray:
    """Pixel coordinates (..., 2) of points (..., 3) given in the camera frame, through the
    intrinsic matrix K (fx, fy, cx, cy; no skew) and the radial distortion."""
    p = np.asarray(points_c, dtype=float)
    xy = distort(p[..., :2] / p[..., 2:3], k1, k2)
    return np.stack([K[0, 0] * xy[..., 0] + K[0, 2], K[1, 1] * xy[..., 1] + K[1, 2]], axis=-1)


def undistort(uv: np.ndarray, K: np.ndarray, k1: float = 0.0, k2: float = 0.0,
              iterations: int = 20) -> np.ndarray:
    """Normalised, undistorted coordinates (..., 2) of pixels (..., 2): the inverse of
    :func:`project`'s distortion by fixed-point iteration (converges for the small
    distortions of a measuring lens)."""
    uv = np.asarray(uv, dtype=float)
    d = np.stack([(uv[..., 0] - K[0, 2]) / K[0, 0], (uv[..., 1] - K[1, 2]) / K[1, 1]], axis=-1)
    if k1 == 0.0 and k2 == 0.0:
        return d
    xy = d.copy()
    for _ in range(iterations):
        r2 = np.sum(xy * xy, axis=-1, keepdims=True)
        xy = d / (1.0 + k1 * r2 + k2 * r2 * r2)
    return xy


def _cross(a, b) -> np.ndarray:
    """a x b of two 3-vectors (np.cross costs 15 times more on vectors this small)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def posit(obj: np.ndarray, xy: np.ndarray, iterations: int = 100, tol: float = 1e-13,
          pinv: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, int]:
    """DeMenthon and Davis's POSIT: the pose (R, T, iterations used) of an object whose
    points ``obj`` (N >= 4, not coplanar, point 0 the reference) are seen at the
    normalised image coordinates ``xy`` (N, 2), so that X_camera = R @ obj + T.

    Each iteration solves the scaled orthographic projection with the perspective
    corrections eps_i of the last one (eps = 0 first), from the pseudo-inverse B of the
    object's vectors M_i - M_0 (``pinv``, if it is given, saves computing it):
    I = B (x_i (1 + eps_i) - x_0), J = B (y_i (1 + eps_i) - y_0); the scale s = (|I| +
    |J|) / 2 gives Z0 = 1 / s, the rows i = I / |I|, j = J / |J|, k = i x j, and
    eps_i = (M_i - M_0) . k / Z0. Without noise it converges to the exact perspective pose.
    """
    obj = np.asarray(obj, dtype=float)
    xy = np.asarray(xy, dtype=float)
    A = obj[1:] - obj[0]
    B = np.linalg.pinv(A) if pinv is None else pinv      # 3 x (N - 1)
    eps = np.zeros(len(obj) - 1)
    x0, y0 = xy[0]
    xs, ys = xy[1:, 0], xy[1:, 1]
    R = np.eye(3)
    Z0 = 1.0
    it = 0
    for it in range(1, iterations + 1):
        I = B @ (xs * (1.0 + eps) - x0)
        J = B @ (ys * (1.0 + eps) - y0)
        nI, nJ = math.sqrt(I @ I), math.sqrt(J @ J)
        i, j = I / nI, J / nJ
        k = _cross(i, j)
        k /= math.sqrt(k @ k)
        j = _cross(k, i)                        # an orthonormal frame
        Z0 = 2.0 / (nI + nJ)
        new = A @ k / Z0
        R = np.vstack([i, j, k])
        done = np.max(np.abs(new - eps)) < tol
        eps = new
        if done:
            break
    T = np.array([x0 * Z0, y0 * Z0, Z0])
    return R, T, it


# -- the image ----------------------------------------------------------------------------
def windows(centres: np.ndarray, size: int) -> np.ndarray:
    """Integer top-left corners (N, 2) of size x size windows centred on ``centres``."""
    return np.floor(np.asarray(centres) - 0.5 * (size - 1) + 0.5).astype(int)


def render(paths: np.ndarray, origins: np.ndarray, size: int, sigma_px: float, peak: float,
           background: float) -> np.ndarray:
    """Noise-free grey levels (N, size, size) of N blobs in their windows: each blob a
    Gaussian spot of standard deviation ``sigma_px`` and height ``peak`` above the
    ``background``, averaged over the S sub-samples of its path ``paths`` (S, N, 2) during
    the exposure (the motion blur). Pixel (r, c) of window n covers the pixel whose centre
    is at (origins[n, 0] + c, origins[n, 1] + r)."""
    grid = np.arange(size, dtype=float)
    u = origins[None, :, 0, None] + grid[None, None, :]              # (1, N, size)
    v = origins[None, :, 1, None] + grid[None, None, :]
    gu = np.exp(-0.5 * ((u - paths[:, :, 0, None]) / sigma_px) ** 2)  # (S, N, size)
    gv = np.exp(-0.5 * ((v - paths[:, :, 1, None]) / sigma_px) ** 2)
    spot = np.einsum("snr,snc->nrc", gv, gu) / len(paths)             # separable Gaussian
    return background + peak * spot


def sensor(image: np.ndarray, noise: float, bits: int, rng: np.random.Generator | None
           ) -> np.ndarray:
    """What the sensor reads: Gaussian pixel noise (grey levels), then quantisation to
    ``bits`` (0: none) with saturation."""
    out = image
    if noise > 0.0 and rng is not None:
        out = out + noise * rng.standard_normal(image.shape)
    if bits > 0:
        out = np.clip(np.round(out), 0.0, 2.0 ** bits - 1.0)
    return out


def centroids(image: np.ndarray, origins: np.ndarray, threshold: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """First-order moments (N, 2) of the grey levels above ``threshold`` in each window,
    in pixels, and the mass above the threshold (N,) (0: the blob is lost)."""
    w = np.clip(image - threshold, 0.0, None)
    size = image.shape[-1]
    grid = np.arange(size, dtype=float)
    mass = w.sum(axis=(1, 2))
    safe = np.where(mass > 0.0, mass, 1.0)
    cu = (w.sum(axis=1) @ grid) / safe + origins[:, 0]
    cv = (w.sum(axis=2) @ grid) / safe + origins[:, 1]
    return np.stack([cu, cv], axis=-1), mass


def blur_centroid_shift(speed_px_s: float, exposure_s: float) -> float:
    """Closed form: a blob moving at constant speed v during an exposure T leaves an image
    whose centroid is at its position at mid-exposure, v T / 2 beyond its position at the
    exposure's start (for a window that holds the whole trail)."""
    return 0.5 * speed_px_s * exposure_s


__all__ = ["look_at", "rotation", "distort", "project", "undistort", "posit", "windows",
           "render", "sensor", "centroids", "blur_centroid_shift"]
