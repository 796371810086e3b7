"""The study's accuracy figures of a run, as the paper defines them.

The error is the distance |X_actual - X_ref| between the true and the reference pose at
every recorded instant of the scenario's metrics window (its ``metrics`` key); as in the
paper, its mean is the static accuracy and its standard deviation the dynamic accuracy
(both in um in the outputs).

Beside them, the error vector e = X_actual - X_ref is split into a constant part and the
rest: the **bias** is the norm of the mean error vector over the window (what an offset in
the forward kinematics or the camera's calibration leaves), the **tracking error** is
|e - mean(e)|, with its mean and standard deviation.
"""
from __future__ import annotations

import numpy as np

from master.cosim import results
from master.cosim.engine import RunResult


def ci95(values) -> float | None:
    """The 95 % confidence half-width of the mean of ``values`` (Student t over them); None
    for fewer than two."""
    values = np.asarray(values, dtype=float)
    n = len(values)
    if n < 2:
        return None
    from scipy.special import stdtrit    # Student's t quantile (scipy.stats: 1.8 s to import)

    return float(stdtrit(n - 1, 0.975) * np.std(values, ddof=1) / np.sqrt(n))


def error_signal(res: RunResult, full: bool = False):
    """Times (s) and position errors (m) over the metrics window (and, with ``full``, the
    reference and actual poses there)."""
    sc = res.scenario
    ref = np.column_stack([res.column(f"{a}.{b}") for a, b in sc.reference])
    act = np.column_stack([res.column(f"{a}.{b}") for a, b in sc.actual])
    t = res.time                # floats, also where data holds a String column
    lo, hi = sc.window
    keep = (t >= lo - 1e-12) & (t <= hi + 1e-12)
    err = np.linalg.norm(act[keep] - ref[keep], axis=1)
    if full:
        return t[keep], err, ref[keep], act[keep]
    return t[keep], err


def start_overshoot(t: np.ndarray, ref: np.ndarray, act: np.ndarray,
                    settle: float = 0.1) -> float:
    """How far (m) the platform runs past the point where the reference first stops.

    ``act`` is taken relative to the run's bias (pass the actual pose less the mean error
    vector), so that a constant offset is not counted as an overshoot.

    The reference's first stop after it starts moving (the square's first corner; the
    circle's end) defines a point, and the reference's direction of motion over the last
    tenth of the way there a direction; the overshoot is the largest excursion of the
    actual pose beyond that point along that direction, from that last tenth to ``settle``
    seconds after the stop (0 if it never gets past).
    """
    step = np.linalg.norm(np.diff(ref, axis=0), axis=1)
    if len(step) == 0 or step.max() <= 0.0:
        return 0.0
    moving = np.flatnonzero(step > 0.01 * step.max())
    start = moving[0]
    after = np.flatnonzero(step[start:] <= 0.01 * step.max())
    stop = start + (after[0] if len(after) else len(step) - start)
    while stop + 1 < len(step) and step[stop + 1] < step[stop]:
        stop += 1                      # on to where the reference comes to rest
    stop = min(stop, len(ref) - 1)
    last = stop - max(1, (stop - start) // 10)
    direction = ref[stop] - ref[last]
    norm = np.linalg.norm(direction)
    if norm == 0.0:
        return 0.0
    direction /= norm
    window = (t >= t[last]) & (t <= t[stop] + settle)
    beyond = (act[window] - ref[stop]) @ direction
    return float(max(beyond.max(), 0.0))


#: the accuracy figures of a run's summary, um
METRICS = ("static_error_um", "dynamic_error_um", "max_error_um", "bias_um",
           "tracking_mean_um", "tracking_std_um", "start_overshoot_um")


def accuracy(res: RunResult) -> dict:
    """The figures of :data:`METRICS` (None each when the scenario has no metrics or the
    run recorded nothing in the window)."""
    sc = res.scenario
    missing = [f"{a}.{b}" for a, b in (*sc.reference, *sc.actual)
               if f"{a}.{b}" not in res.columns]
    stats = dict.fromkeys(METRICS)
    if sc.reference and not missing and len(res.data):
        t, err, ref, act = error_signal(res, full=True)
        if len(err):
            mean_vec = (act - ref).mean(axis=0)
            track = np.linalg.norm(act - ref - mean_vec, axis=1)
            stats = {"static_error_um": float(np.mean(err) * 1e6),
                     "dynamic_error_um": float(np.std(err) * 1e6),
                     "max_error_um": float(np.max(err) * 1e6),
                     "bias_um": float(np.linalg.norm(mean_vec) * 1e6),
                     "tracking_mean_um": float(np.mean(track) * 1e6),
                     "tracking_std_um": float(np.std(track) * 1e6),
                     "start_overshoot_um": start_overshoot(t, ref, act - mean_vec) * 1e6}
    return stats


def summary(res: RunResult) -> dict:
    """The run's summary with its accuracy (what ``summary.json`` holds)."""
    return results.summary(res, accuracy)
