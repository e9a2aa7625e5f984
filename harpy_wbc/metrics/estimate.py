"""The estimate's errors against the simulator's state, from a run's log (world frame, SI units)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from harpy_wbc.log import SimLog
from harpy_wbc.world.frames import base_rotation


def estimate_errors(log: SimLog) -> dict:
    """Per tick, the estimate's error against the simulator's state at the same time (arrays, SI, world frame).

    Returns ``t`` (s), ``position`` (n x 3, m), ``velocity`` (n x 3, m/s), ``attitude`` (n x 3, rad: the error as a
    world-frame rotation vector, x and y the tilt, z the yaw), and ``true_velocity`` (n x 3, m/s); empty without the
    log's estimate columns (``estimate_t``, ``estimate_q``, ``estimate_v``).
    """
    if not log.has("estimate_t"):
        return {}
    index = {round(float(t), 6): k for k, t in enumerate(np.asarray(log.t, dtype=float))}
    rows = [(j, index[round(float(t), 6)]) for j, t in enumerate(log.estimate_t) if round(float(t), 6) in index]
    t, dp, dv, de, vt = [], [], [], [], []
    for j, k in rows:
        q, v = log.estimate_q[j], log.estimate_v[j]
        q_true, v_true = log.q[k], log.v[k]
        R, R_est = base_rotation(q_true), base_rotation(q)
        t.append(log.t[k])
        dp.append(q[0:3] - q_true[0:3])
        vt.append(R @ v_true[0:3])
        dv.append(R_est @ v[0:3] - vt[-1])
        de.append(R @ pin.log3(R.T @ R_est))
    return {"t": np.array(t), "position": np.array(dp).reshape(-1, 3), "velocity": np.array(dv).reshape(-1, 3),
            "attitude": np.array(de).reshape(-1, 3), "true_velocity": np.array(vt).reshape(-1, 3)}


def estimation_errors(log: SimLog, estimator=None) -> dict:
    """The estimate's errors against the simulator's state (:func:`estimate_errors`), for the metrics JSON.

    Returns ``horizontal_drift_m`` (end and max), ``height_error_m`` (RMS and max), ``velocity_error_mps``
    (world frame, RMS and max of the norm), ``tilt_error_deg`` (roll and pitch, RMS and max of the norm),
    ``yaw_error_deg`` (max), and with the ``estimator`` (a
    :class:`~harpy_wbc.estimation.base_state.BaseStateEstimator`) ``imu_spikes_ignored`` and ``contacts_rejected`` (foot-ticks
    planned down, found airborne).
    """
    e = estimate_errors(log)
    if not e or not len(e["t"]):
        return {}
    dp = e["position"]
    horizontal = np.hypot(dp[:, 0], dp[:, 1])
    speed_error = np.linalg.norm(e["velocity"], axis=1)
    tilt = np.degrees(np.hypot(e["attitude"][:, 0], e["attitude"][:, 1]))
    yaw = np.degrees(np.abs(e["attitude"][:, 2]))

    def rms(x):
        return float(np.sqrt(np.mean(np.square(x))))

    out = {"horizontal_drift_m": {"end": round(float(horizontal[-1]), 4), "max": round(float(horizontal.max()), 4)},
           "height_error_m": {"rms": round(rms(dp[:, 2]), 4), "max": round(float(np.abs(dp[:, 2]).max()), 4)},
           "velocity_error_mps": {"rms": round(rms(speed_error), 4), "max": round(float(speed_error.max()), 4)},
           "tilt_error_deg": {"rms": round(rms(tilt), 3), "max": round(float(tilt.max()), 3)},
           "yaw_error_deg": {"max": round(float(yaw.max()), 3)}}
    if estimator is not None:
        out["imu_spikes_ignored"] = int(estimator.spikes)
        out["contacts_rejected"] = int(estimator.contacts_rejected)
    return out
