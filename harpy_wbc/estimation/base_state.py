r"""The floating base's state from what the robot senses: IMU, joint encoders and the feet's contacts.

The whole-body controller needs the base's pose and twist; the simulator knows them, a robot does not. This
estimator builds them from the :class:`~harpy_wbc.types.Measurement`'s sensor fields only (``imu_rpy``,
``imu_gyro``, ``imu_accel``, the joint and ankle-spring readings in ``q`` and ``v``) and from which feet
the controller has planned on the ground. It never reads the base entries of ``q`` and ``v``
(:meth:`BaseStateEstimator.reset` takes the start pose once: the world frame is where the robot starts).

**Attitude** (a complementary filter on SO(3), base frame). Each tick the gyro is integrated,
:math:`R \leftarrow R \exp([\omega] \Delta t)`, and then pulled toward the IMU's own orientation
:math:`R_{imu}`: with :math:`e = \log(R^T R_{imu})`, :math:`R \leftarrow R \exp([k e])`,
:math:`k = \Delta t / \tau`. An innovation :math:`|e|` above ``spike_gate`` is a spike (the thesis's IMU threw
15 deg ones) and is ignored; ``gate_ticks`` in a row are not a spike, and the filter takes the IMU's reading.

**Position and velocity** (the linear Kalman filter of MIT's Cheetah 3, Bledt et al. 2018, for a biped).
State :math:`x = [p, v, c_l, c_r]` (world frame, m and m/s): base position and velocity, the feet's sphere
centres. Prediction with the accelerometer's specific force :math:`f` (base frame):
:math:`a = R f + g`, :math:`p \leftarrow p + v \Delta t + a \Delta t^2 / 2`, :math:`v \leftarrow v + a \Delta t`,
feet unchanged. A foot planned on the ground with weight :math:`w` gives three measurements, each with its
variance divided by :math:`w^2` (a foot being loaded is trusted as its load grows):

* kinematics: :math:`c_i - p = R\, r_i(q_j)`, the foot centre from the base by the joint encoders;
* no slip: :math:`v = -R\,(\dot r_i + \omega \times r_i + \omega_{foot} \times d)`, the contact point at rest
  (:math:`d = R^T (0, 0, -r_{foot})`, the sphere's bottom, as the QP's contact task has it);
* ground: :math:`c_{i,z} = h(c_{i,x}, c_{i,y}) + r_{foot} / n_z`, the sphere on the known terrain.

A foot planned down may be in the air (the robot hops, a foot lifts early): its no-slip row is then wrong by the
foot's whole velocity. Each planted foot's velocity innovation :math:`\nu_i` is tested against its covariance
:math:`S_i` (the chi-square test of Bloesch et al. 2013): with :math:`\nu_i^T S_i^{-1} \nu_i` above ``contact_gate``
the foot is taken as airborne for the tick, unless its ankle spring is compressed past ``loaded_spring`` (the
spring's preload is passed only under load: a sensor of contact that cannot hop). Feet planned down but all
rejected for ``relock_time`` are taken as down again, with the base velocity's variance raised to the innovation's
(the estimate, not the feet, has gone wrong: a filter that rejects every foot would never come back). After a flight
(no foot down for ``flight_time``) a planned foot counts only once its spring is loaded: the landing's plan comes from
the estimated clearance, which drifted in the air, and the velocity's variance has grown enough to pass a foot that is
still swinging down. A foot in the air is forgotten: its centre is put at :math:`p + R r_i` with a large variance and
no correlation, so it lands without pulling the base. The horizontal position is unobservable (only its rate is
measured): it drifts, as on a robot without vision. Units SI; ``q``/``v`` in Pinocchio's layout.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable

import numpy as np
import pinocchio as pin
from scipy.linalg.lapack import dpotrf as _potrf
from scipy.linalg.lapack import dpotrs as _potrs

from harpy_wbc.errors import HarpyError, ParameterError
from harpy_wbc.model.robot import FOOT_FRAMES, SPRING_JOINTS, HarpyModel
from harpy_wbc.world.constants import GRAVITY, SIDES
from harpy_wbc.world.frames import base_rotation

if TYPE_CHECKING:
    from harpy_wbc.types import Measurement

_GRAVITY_WORLD = np.array([0.0, 0.0, -GRAVITY])  # m/s^2
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_EYE3 = np.eye(3)
_FREE_FOOT_VARIANCE = 1.0  # m^2: a foot in the air is this uncertain (1 m), and uncorrelated with the base


@dataclass
class EstimatorConfig:
    """Noise figures and gains of :class:`BaseStateEstimator` (SI; standard deviations unless said).

    Attributes:
        attitude_time_constant: s, how slowly the gyro's integral is pulled to the IMU's orientation.
        spike_gate: rad, an IMU orientation this far from the gyro's prediction is a spike and ignored.
        gate_ticks: that many gated readings in a row are taken as the truth (the filter has drifted).
        accel_noise: m/s^2, the accelerometer's noise in the prediction (plus the model's error).
        position_walk: m/sqrt(s), the base position's own random walk.
        foot_walk: m/sqrt(s), a planted foot's random walk (slip, rolling).
        kinematics_noise: m, the foot's position from the encoders and the link lengths.
        slip_noise: m/s, the planted foot's velocity: a loaded foot sinks into MuJoCo's soft floor (0.06 m/s RMS in
            stance), slips and rolls. 0.1 measured better than 0.05 (the 35 deg slope on the estimate: 5 of 6 seeds
            against 3; the legs alone's 1 N s pushes 14 of 16 against 11); 0.2 gave 6 of 6 and 13 of 16.
        ground_noise: m, the foot's height on the terrain.
        contact_gate: a planted foot whose velocity innovation's squared Mahalanobis length exceeds this is taken
            as airborne (16.3: the chi-square test of 3 degrees of freedom at 99.9 %).
        loaded_spring: m, an ankle spring compressed past this is loaded: its foot is down whatever the test says.
        relock_time: s, planned feet all rejected this long are accepted again (longer than a hop).
        level_time: s after the reset, at rest, over which the accelerometer levels the IMU: the gravity it reads gives
            the true roll and pitch, and their difference from the IMU's own is its tilt bias, taken off every later
            reading (0: no levelling). Over that time the attitude is the gyro's alone, from the start pose.
        gyro_bias_time_constant: s, how fast the gyro's bias is learnt from the attitude innovation (an integral on it,
            as Mahony's filter has; 0: no bias estimate).
        flight_time: s, with no foot down this long the robot has flown: the first feet planned down after it count
            only once their springs are loaded (a jump's walker lands a foot by its estimated clearance, which has
            drifted in the flight, and after it the velocity's variance lets an airborne foot pass the test).
    """

    attitude_time_constant: float = 0.5
    spike_gate: float = math.radians(5.0)
    gate_ticks: int = 25
    accel_noise: float = 0.5
    position_walk: float = 0.001
    foot_walk: float = 0.01
    kinematics_noise: float = 0.005
    slip_noise: float = 0.1
    ground_noise: float = 0.005
    contact_gate: float = 16.3
    loaded_spring: float = 0.001
    relock_time: float = 0.2
    flight_time: float = 0.3
    gyro_bias_time_constant: float = 1.0
    level_time: float = 0.4

    def __post_init__(self):
        if not (isinstance(self.level_time, (int, float)) and self.level_time >= 0.0):
            raise ParameterError(f"EstimatorConfig.level_time must be >= 0 s (0: no levelling), got {self.level_time!r}")
        if not (isinstance(self.gyro_bias_time_constant, (int, float)) and self.gyro_bias_time_constant >= 0.0):
            raise ParameterError(f"EstimatorConfig.gyro_bias_time_constant must be >= 0 s (0: no bias estimate), "
                                 f"got {self.gyro_bias_time_constant!r}")
        for name in ("attitude_time_constant", "spike_gate", "accel_noise", "position_walk", "foot_walk",
                     "kinematics_noise", "slip_noise", "ground_noise", "contact_gate", "loaded_spring", "relock_time",
                     "flight_time"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(f"EstimatorConfig.{name} must be a positive number, got {value!r}")
        if not (isinstance(self.gate_ticks, int) and self.gate_ticks >= 1):
            raise ParameterError(f"EstimatorConfig.gate_ticks must be an integer >= 1, got {self.gate_ticks!r}")


def _mahalanobis3(S: np.ndarray, nu: np.ndarray) -> float:
    """``nu^T S^-1 nu`` for a symmetric positive 3 x 3 ``S`` (its adjugate, no LAPACK call)."""
    (a, b, c), (_, d, e), (_, _, f) = S.tolist()
    x, y, z = nu.tolist()
    A, B, C = d * f - e * e, c * e - b * f, b * e - c * d
    det = a * A + b * B + c * C
    D, E, F = a * f - c * c, b * c - a * e, a * d - b * b
    return (A * x * x + D * y * y + F * z * z + 2.0 * (B * x * y + C * x * z + E * y * z)) / det


class BaseStateEstimator:
    """Base pose and twist from the IMU, the encoders and the planned contacts (module doc).

    Args:
        robot: the model whose kinematics turn the joint readings into foot positions.
        dt: s, the control period (one call per period).
        ground: ``(x, y) -> z`` of the terrain under a foot (m, world); None: flat at z = 0.
        normal: ``(x, y) -> rotation`` whose z axis is the ground's normal; None: flat.
        config: noise figures and gains.
    """

    def __init__(self, robot: HarpyModel, dt: float, ground: Callable[[float, float], float] | None = None,
                 normal: Callable[[float, float], np.ndarray] | None = None, config: EstimatorConfig | None = None):
        if not (isinstance(dt, (int, float)) and dt > 0):
            raise ParameterError(f"estimator dt must be > 0 s, got {dt!r}")
        self.robot, self.dt = robot, float(dt)
        self.config = config or EstimatorConfig()
        self.ground = ground or (lambda x, y: 0.0)
        self.normal = normal
        self.model = robot.model
        self.data = self.model.createData()
        self.foot_ids = [robot.frame_ids[f] for f in FOOT_FRAMES]
        self.foot_radius = robot.params.geometry.foot_radius
        self.rotation = np.eye(3)
        self.x = np.zeros(12)
        self.P = np.eye(12) * 1e-6
        c = self.config
        rows = []  # per foot, the measurement rows of its state (module doc): c_i - p (3), v (3), c_i,z (1)
        for i in range(2):
            h = np.zeros((7, 12))
            h[0:3, 6 + 3 * i:9 + 3 * i] = np.eye(3)
            h[0:3, 0:3] = -np.eye(3)
            h[3:6, 3:6] = np.eye(3)
            h[6, 8 + 3 * i] = 1.0
            rows.append(h)
        self._variance = np.array([c.kinematics_noise ** 2] * 3 + [c.slip_noise ** 2] * 3 + [c.ground_noise ** 2])
        self._Q = np.zeros(12)
        self._Q[0:3] = c.position_walk ** 2 * dt
        self._Q[3:6] = (c.accel_noise * dt) ** 2  # the accelerometer's error, integrated over the period
        self._Q[6:12] = c.foot_walk ** 2 * dt
        self.spring_q = [robot.q_index[name] for name in SPRING_JOINTS]
        self.spikes = 0  # IMU readings ignored as spikes
        self.contacts_rejected = 0  # ticks a planned foot was taken as airborne by the innovation test
        self._all_rejected_since: float | None = None  # s of estimator time: every planned foot rejected since
        self._time = 0.0
        self._last_down = 0.0  # s of estimator time: the last tick a foot was taken as down
        self._ticks = 0
        self._H = {feet: np.vstack([rows[i] for i in feet]) for feet in ((0,), (1,), (0, 1))}  # per set of planted feet
        self._ground_at: list = [None, None]  # per foot: (x, y, its sphere centre's height there), while it stays put
        self._gated = 0
        self._started = False
        self.gyro_bias = np.zeros(3)  # rad/s, base frame: the gyro's estimated bias
        self.tilt_bias = np.zeros(2)
        self._level_sum, self._level_n = np.zeros(5), 0

    # ------------------------------------------------------------------------------------------------
    def reset(self, q: np.ndarray, v: np.ndarray | None = None) -> None:
        """Start from the pose ``q`` (and velocity ``v``) in Pinocchio's layout: the world is where the robot starts."""
        q = np.asarray(q, dtype=float)
        self.rotation = base_rotation(q)
        self.x[:] = 0.0
        self.x[0:3] = q[0:3]
        if v is not None:
            self.x[3:6] = self.rotation @ np.asarray(v, dtype=float)[0:3]
        rel, _ = self._feet(q, np.zeros(self.model.nv) if v is None else np.asarray(v, float))
        for i in range(2):
            self.x[6 + 3 * i:9 + 3 * i] = self.x[0:3] + rel[i]
        self.P = np.eye(12) * 1e-6
        self.spikes, self._gated, self._started = 0, 0, True
        self._last_imu: tuple | None = None  # the last (rpy, gyro) read: a reading equal to it is the IMU holding
        self.gyro_bias = np.zeros(3)
        self.tilt_bias = np.zeros(2)  # rad: the IMU's roll and pitch bias, from the levelling
        self._level_sum, self._level_n = np.zeros(5), 0  # accelerometer (3) and IMU roll, pitch sums while levelling
        self.contacts_rejected, self._all_rejected_since, self._time = 0, None, 0.0
        self._ground_at, self._ticks, self._last_down = [None, None], 0, 0.0

    def _surface(self, foot: int, x: float, y: float) -> float:
        """The height of foot ``foot``'s sphere centre on the terrain under (x, y) (m): ``h + r / n_z``, looked up
        again only when the foot has moved 1 mm."""
        cached = self._ground_at[foot]
        if cached is None or abs(cached[0] - x) > 1e-3 or abs(cached[1] - y) > 1e-3:
            nz = 1.0 if self.normal is None else float(self.normal(x, y)[2, 2])
            cached = self._ground_at[foot] = (x, y, self.ground(x, y) + self.foot_radius / nz)
        return cached[2]

    def _feet(self, q: np.ndarray, v: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Per foot: the sphere centre from the base (world-aligned, m) and the contact point's velocity relative
        to the base's translation (world-aligned, m/s), from the joints and the estimated attitude and gyro."""
        R = self.rotation
        q_local = q.copy()
        q_local[0:7] = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]  # the base frame as the world: base-frame kinematics
        v_local = v.copy()
        v_local[0:3] = 0.0
        pin.forwardKinematics(self.model, self.data, q_local, v_local)
        pin.updateFramePlacements(self.model, self.data)
        d_base = R.T @ np.array([0.0, 0.0, -self.foot_radius])
        rel, vel = [], []
        for fid in self.foot_ids:
            rel.append(R @ self.data.oMf[fid].translation)
            twist = pin.getFrameVelocity(self.model, self.data, fid, _LWA)
            w = twist.angular
            vel.append(R @ (twist.linear + np.array([w[1] * d_base[2] - w[2] * d_base[1], w[2] * d_base[0] - w[0] * d_base[2],
                                                     w[0] * d_base[1] - w[1] * d_base[0]])))
        return rel, vel

    def _attitude(self, rpy: np.ndarray, gyro: np.ndarray, pull: bool = True) -> None:
        c = self.config
        R = self.rotation @ pin.exp3((gyro - self.gyro_bias) * self.dt)
        if not pull:  # levelling: the gyro alone from the start pose
            self.rotation = R
            return
        measured = pin.rpy.rpyToMatrix(*rpy)
        e = pin.log3(R.T @ measured)
        error = math.sqrt(float(e @ e))
        if error > c.spike_gate and self._gated + 1 < c.gate_ticks:
            self._gated += 1
            self.spikes += 1
        elif error > c.spike_gate:  # gated for gate_ticks in a row: the filter, not the IMU, is off
            R, self._gated = measured, 0
        else:
            R, self._gated = R @ pin.exp3(e * min(1.0, self.dt / c.attitude_time_constant)), 0
            held = self._last_imu is not None and np.array_equal(rpy, self._last_imu[0]) and \
                np.array_equal(gyro, self._last_imu[1])  # a noisy sensor never repeats itself: it is holding a value
            if c.gyro_bias_time_constant > 0 and not held:  # a lasting innovation is the gyro's bias: integrate it out
                self.gyro_bias = self.gyro_bias - e * (self.dt / (c.attitude_time_constant * c.gyro_bias_time_constant))
        self._last_imu = (rpy.copy(), gyro.copy())
        self._ticks += 1
        if self._ticks % 256 == 0:  # keep it a rotation (products of exp3 drift by about 1e-16 a tick)
            R = pin.Quaternion(R).normalized().toRotationMatrix()
        self.rotation = R

    def update(self, imu_rpy: np.ndarray, imu_gyro: np.ndarray, imu_accel: np.ndarray, q: np.ndarray, v: np.ndarray,
               contact: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
        """One control period: the estimated ``(q, v)`` in Pinocchio's layout (joints as measured).

        Args:
            imu_rpy: the IMU's orientation, roll, pitch, yaw (rad).
            imu_gyro: its rate (rad/s, base frame).
            imu_accel: its specific force (m/s^2, base frame).
            q: the measured configuration; only its joint and spring entries are read.
            v: the measured velocity; only its joint and spring entries are read.
            contact: per side, the planned contact weight in [0, 1] (0: in the air).
        """
        if not self._started:
            raise ParameterError("BaseStateEstimator.update before reset: give it the start pose first")
        gyro = np.asarray(imu_gyro, dtype=float)
        accel = np.asarray(imu_accel, dtype=float)
        rpy = np.asarray(imu_rpy, dtype=float)
        if not math.isfinite(float(gyro.sum() + accel.sum() + rpy.sum())):  # (a NaN or inf anywhere carries through)
            raise ParameterError(f"IMU reading is not finite: rpy {rpy.tolist()}, gyro {gyro.tolist()}, accel {accel.tolist()}")
        c, dt = self.config, self.dt
        levelling = self._time < c.level_time
        if levelling:  # at rest: gather the gravity the accelerometer reads and the IMU's tilt
            self._level_sum += np.concatenate([accel, rpy[:2]])
            self._level_n += 1
        elif self._level_n:  # done: the IMU's tilt bias against the accelerometer's level
            # less the mean acceleration the legs' kinematics measured over the window (the first weight shift)
            f = self._level_sum[:3] / self._level_n - self.rotation.T @ (self.x[3:6] / self._time)
            if abs(float(np.linalg.norm(f)) - GRAVITY) < 0.1 * GRAVITY:  # it read gravity: it was standing, not flying
                roll, pitch = math.atan2(f[1], f[2]), math.atan2(-f[0], math.hypot(f[1], f[2]))
                self.tilt_bias = self._level_sum[3:5] / self._level_n - np.array([roll, pitch])
            self._level_n = 0
        rpy = np.array([rpy[0] - self.tilt_bias[0], rpy[1] - self.tilt_bias[1], rpy[2]])
        self._attitude(rpy, gyro, pull=not levelling)
        R = self.rotation
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float).copy()
        v[3:6] = gyro - self.gyro_bias
        rel, vel = self._feet(q, v)

        # predict
        a = R @ accel + _GRAVITY_WORLD
        x, P = self.x, self.P
        x[0:3] += x[3:6] * dt + 0.5 * a * dt * dt
        x[3:6] += a * dt
        weights = [min(max(float(contact.get(side, 0.0)), 0.0), 1.0) for side in SIDES]
        P[0:3, :] += dt * P[3:6, :]  # F P F^T with F = [[I, dt I], [0, I]] on (p, v), identity on the feet
        P[:, 0:3] += dt * P[:, 3:6]
        P.flat[::13] += self._Q
        for i, w in enumerate(weights):  # a foot in the air: forgotten, put where the legs say
            if w <= 0.0:
                s = slice(6 + 3 * i, 9 + 3 * i)
                x[s] = x[0:3] + rel[i]
                P[s, :] = 0.0
                P[:, s] = 0.0
                P[s, s] = _EYE3 * _FREE_FOOT_VARIANCE

        # the planted feet that are down: a loaded spring, or a velocity innovation within the gate
        self._time += dt
        planned = [i for i, w in enumerate(weights) if w > 0.0]
        landing = self._time - self._last_down > c.flight_time  # after a flight only a loaded foot is down
        active, worst = [], 0.0
        for i in planned:
            trust = 1.0 / max(weights[i], 0.05) ** 2
            if q[self.spring_q[i]] < c.loaded_spring:
                if landing:
                    self.contacts_rejected += 1
                    continue
                nu = -vel[i] - x[3:6]
                S = P[3:6, 3:6] + _EYE3 * (c.slip_noise ** 2 * trust)
                if _mahalanobis3(S, nu) > c.contact_gate:
                    self.contacts_rejected += 1
                    worst = max(worst, float(nu @ nu))
                    continue
            active.append(i)
        if planned and not active:
            if self._all_rejected_since is None:
                self._all_rejected_since = self._time
            elif self._time - self._all_rejected_since >= c.relock_time:  # the estimate has gone wrong, not the feet
                active = planned
                P[3:6, 3:6] += _EYE3 * worst
                self._all_rejected_since = None
        else:
            self._all_rejected_since = None
        # correct with them: per foot the rows of c_i - p, v and c_i,z (self._H)
        if active:
            self._last_down = self._time
            H = self._H[tuple(active)]
            y = np.empty(7 * len(active))
            variance = np.empty(7 * len(active))
            for n, i in enumerate(active):
                s = 6 + 3 * i
                y[7 * n:7 * n + 3] = rel[i]
                y[7 * n + 3:7 * n + 6] = -vel[i]
                y[7 * n + 6] = self._surface(i, float(x[s]), float(x[s + 1]))
                variance[7 * n:7 * n + 7] = self._variance / max(weights[i], 0.05) ** 2
            PHt = P @ H.T
            S = H @ PHt
            S.flat[::S.shape[0] + 1] += variance
            factor, info = _potrf(S, lower=1, clean=0)  # S is symmetric positive: Cholesky (numpy's general solve
            if info != 0:  # took 45 us here against potrs' few: LAPACK through scipy, measured in the loop)
                raise HarpyError(f"estimator innovation covariance is not positive definite (LAPACK info {info})")
            K = _potrs(factor, PHt.T, lower=1)[0].T
            x += K @ (y - H @ x)
            P = P - K @ PHt.T
            P = 0.5 * (P + P.T)
        self.x, self.P = x, P

        q_est = q.copy()
        q_est[0:3] = x[0:3]
        quat = pin.Quaternion(R)
        q_est[3:7] = [quat.x, quat.y, quat.z, quat.w]
        v_est = v  # (joint rates as measured, the gyro's rate)
        v_est[0:3] = R.T @ x[3:6]
        return q_est, v_est

    def __call__(self, m: "Measurement", contact: dict[str, float]) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`update` from a :class:`~harpy_wbc.types.Measurement`."""
        if m.imu_accel is None:
            raise ParameterError("the base-state estimator needs the IMU's accelerometer: Measurement.imu_accel is None")
        return self.update(m.imu_rpy, m.imu_gyro, m.imu_accel, m.q, m.v, contact)
