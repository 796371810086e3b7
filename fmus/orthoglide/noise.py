"""Counter-based random numbers for the compiled steps: Philox4x64-10 and Gaussian draws.

A component's noise is a pure function of its seed, a stream number and a counter (for a
camera, the frame's index): draw ``k`` of a stream is the same whichever order, mode or
FMU flavour asks for it, and needs no generator state to save or restore. The bits are
those of Salmon et al.'s Philox4x64 with 10 rounds (Random123, "Parallel random numbers:
as easy as 1, 2, 3", SC 2011), the generator NumPy ships as ``numpy.random.Philox``: the
tests check :func:`philox` against it. Gaussian values come from pairs of 53-bit
uniforms by the Box-Muller transform.

Keys: ``(seed, stream)``; counters: ``(index, sub, 0, 0)``.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import numba_cache  # noqa: F401  (installs the content-addressed numba cache)

_M0 = np.uint64(0xD2E7470EE14C6C93)
_M1 = np.uint64(0xCA5A826395121157)
_W0 = np.uint64(0x9E3779B97F4A7C15)
_W1 = np.uint64(0xBB67AE8584CAA73B)
_LOW32 = np.uint64(0xFFFFFFFF)
_S32 = np.uint64(32)
_S11 = np.uint64(11)
_TWO_M53 = 2.0 ** -53
_TWO_PI = 2.0 * math.pi

#: stream numbers of the components' draws (one key each with the seed)
CAMERA_NOISE = 1
#: the image camera's: its pixels' noise, its delivery jitter, its calibration errors
IMAGE_PIXELS = 2
IMAGE_JITTER = 3
IMAGE_CALIBRATION = 4


@njit(cache=True)
def _mulhilo(a, b):
    """The high and low 64 bits of the 128-bit product of two uint64 values."""
    lo = a * b
    a0 = a & _LOW32
    a1 = a >> _S32
    b0 = b & _LOW32
    b1 = b >> _S32
    p00 = a0 * b0
    p01 = a0 * b1
    p10 = a1 * b0
    mid = (p00 >> _S32) + (p01 & _LOW32) + (p10 & _LOW32)
    hi = a1 * b1 + (p01 >> _S32) + (p10 >> _S32) + (mid >> _S32)
    return hi, lo


@njit(cache=True)
def philox(c0, c1, c2, c3, k0, k1):
    """Philox4x64-10 of the counter (c0..c3) under the key (k0, k1): four uint64."""
    for r in range(10):
        if r > 0:
            k0 = k0 + _W0
            k1 = k1 + _W1
        hi0, lo0 = _mulhilo(_M0, c0)
        hi1, lo1 = _mulhilo(_M1, c2)
        c0, c1, c2, c3 = hi1 ^ c1 ^ k0, lo1, hi0 ^ c3 ^ k1, lo0
    return c0, c1, c2, c3


@njit(cache=True)
def _uniform(r):
    """A uint64 as a uniform value in (0, 1): its 53 high bits, centred in their cell."""
    return (np.float64(r >> _S11) + 0.5) * _TWO_M53


@njit(cache=True)
def normals(seed, stream, index, sub):
    """Four independent standard normal values, the draw ``(index, sub)`` of a stream.

    ``seed``, ``stream`` (non-negative integers below 2^63) and ``index``, ``sub`` (which
    may be negative: they are taken modulo 2^64) as floats or integers."""
    r0, r1, r2, r3 = philox(np.uint64(np.int64(index)), np.uint64(np.int64(sub)),
                            np.uint64(0), np.uint64(0), np.uint64(np.int64(seed)),
                            np.uint64(np.int64(stream)))
    a = math.sqrt(-2.0 * math.log(_uniform(r0)))
    b = math.sqrt(-2.0 * math.log(_uniform(r2)))
    ta = _TWO_PI * _uniform(r1)
    tb = _TWO_PI * _uniform(r3)
    return a * math.cos(ta), a * math.sin(ta), b * math.cos(tb), b * math.sin(tb)
