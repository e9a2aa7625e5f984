r"""The whole-body QP, written out and built (the solve is in :mod:`harpy_wbc.wbc.solve`).

**Decision vector** :math:`x = [\dot v\ (14),\ f_L\ (3),\ f_R\ (3),\ t_L\ (2),\ t_R\ (2),\ \lambda\ (2)]`:
joint-space accelerations (Pinocchio layout), the ground reaction force on each foot at its contact
point (world frame, N), each thruster's force in its own frame's x-z plane :math:`t = (t_x, t_z)` (N;
:math:`t_z` along the fan axis, :math:`t_x` from the pitch gimbal), and the force of each ankle
spring's preload stop (N). The joint torques are an exact affine function of :math:`x` (below) and are
eliminated from the variables; their limits are rows of the inequality constraints.

**Dynamics.** :math:`M \dot v + h = S^T \tau + \sum_i J_{c,i}^T f_i + \sum_j J_{t,j}^T R_{t,j} [t_{x,j}, 0, t_{z,j}]
+ \tau_p + E \lambda` with the passive forces :math:`\tau_p` (ankle springs :math:`-(F_0 + k s) - c \dot s`,
drive damping :math:`-b \dot q`). The 6 floating-base rows and the 2 spring rows are equalities; the 6
actuated rows give :math:`\tau(x)`.

**Constraints.** Friction pyramid inscribed in the cone with a margin,
:math:`|f_{t1}|, |f_{t2}| \le \mu (1 - m) / \sqrt 2\, (f_n - \alpha \delta)`, in the contact frame (``delta``,
``friction_normal_margin``, 0 by default: the realised normal force falls short of the plan by a few newtons); normal force between
:math:`\alpha f_{min}` and :math:`\alpha f_{max}` where :math:`\alpha \in [0, 1]` ramps a contact in and out
(a foot off the ground has :math:`f = 0`); :math:`|\tau(x)| \le \tau_{max}`; thrust inside the gimbal cone
:math:`|t_x| \le \tan\gamma\, t_z`, its magnitude below the fan's reachable maximum (chords of the circle,
an inner approximation) and, along the previous thrust direction, above its reachable minimum (the
first-order spin-up lag bounds how fast thrust changes: :math:`T_{next} = \beta T + (1 - \beta) T_{cmd}`,
:math:`\beta = e^{-\Delta t/\tau}`); with ``hold_gimbals``, :math:`|t_x| \le \beta |t_{x,prev}| + \dot t_{slew} \Delta t`
(the tilt held); optionally, while a foot is down, the fans' vertical thrust at most a fraction of the weight;
actuated joint accelerations that keep each joint in range over a short horizon and below its speed limit; a
spring on its stop (:math:`s < 1` mm) has :math:`\lambda \ge 0`, :math:`\ddot s \ge 0` (:math:`= 0` for a foot in
the air), otherwise :math:`\lambda = 0`.

**Tasks** (weighted least squares :math:`w \|A x - b\|^2`, each named): ``contact_<side>``: a foot
in contact keeps its contact point still, :math:`J_c \dot v + \dot J_c v = -k_v v_t` (its tangential velocity
damped; its normal motion is the ground's to stop), with a weight
(1e4) that dominates every other task. It is a task, not a hard equality, because right after a push
the feet may already slide, and a hard zero acceleration together with the friction cone is then
infeasible; ``com`` (CoM acceleration from a
PD on the reference), ``torso`` (base angular acceleration from a PD on orientation), ``swing_<side>``
(foot acceleration from the Bezier reference), ``posture``, ``angular_momentum`` (damp the centroidal
angular momentum), ``thrust_effort``, ``thrust_smoothness``, ``thrust_tracking`` (a given thrust plan,
the MPC's), ``force_regularization``, and a small ``acceleration_regularization``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from harpy_wbc import native as native_tick
from harpy_wbc.errors import ParameterError, UnknownNameError, is_nonnegative_number
from harpy_wbc.model.robot import ACTUATED_JOINTS, SPRING_JOINTS, THRUSTER_FRAMES, HarpyModel
from harpy_wbc.wbc.contact import Contact
from harpy_wbc.wbc.state import RobotState, native_state_prototype
from harpy_wbc.wbc.task import Task
from harpy_wbc.wbc.thruster import Thruster
from harpy_wbc.world.constants import GRAVITY, SIDES

SPRING_STOP_TOLERANCE = 1e-3  # m


# a contact weight below this is a foot out of contact: a ramp's last tick in floating point (1e-13) otherwise leaves
# an active foot held to 2e-11 N, which made DAQP find the QP infeasible (walking in place: 10 ticks in 10 000)
MIN_CONTACT_WEIGHT = 1e-6


def inscribed_friction(friction: float, margin: float) -> float:
    """The per-axis coefficient of the friction pyramid inscribed in the cone ``friction`` with ``margin``:
    ``|f_t1|, |f_t2| <= mu (1 - margin) / sqrt 2 f_n``."""
    return friction * (1.0 - margin) / math.sqrt(2.0)


@dataclass(frozen=True)
class Layout:
    """Slices of the decision vector."""

    nv: int = 14

    @property
    def dv(self) -> slice:
        return slice(0, self.nv)

    def force(self, i: int) -> slice:
        return slice(self.nv + 3 * i, self.nv + 3 * i + 3)

    def thrust(self, j: int) -> slice:
        return slice(self.nv + 6 + 2 * j, self.nv + 8 + 2 * j)

    def stop(self, k: int) -> int:
        return self.nv + 10 + k

    @property
    def forces(self) -> slice:
        """Both feet's forces, [f_L, f_R]."""
        return slice(self.nv, self.nv + 6)

    @property
    def thrusts(self) -> slice:
        """Both thrusters' (t_x, t_z), [t_L, t_R]."""
        return slice(self.nv + 6, self.nv + 10)

    def thrust_x(self, j: int) -> int:
        """The column of thruster ``j``'s horizontal (gimbal) thrust t_x."""
        return self.nv + 6 + 2 * j

    @property
    def size(self) -> int:
        return self.nv + 12


DEFAULT_WEIGHTS = {
    "contact": 1e4, "com": 100.0, "torso": 30.0, "swing": 100.0, "posture": 0.3, "angular_momentum": 0.3,
    "thrust_effort": 5e-2, "thrust_smoothness": 1e-2, "thrust_net_horizontal": 0.0, "thrust_tracking": 1.0,
    "force_regularization": 1e-4, "acceleration_regularization": 1e-6, "spring_damping": 0.0, "spring_load": 1.0}


def _check_weight(name, value) -> float:
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value >= 0):
        raise ParameterError(f"task weight {name!r} must be a finite number >= 0, got {value!r}")
    return float(value)


class TaskWeights(dict):
    """The built-in tasks' weights by name: an unknown name is refused (:class:`~harpy_wbc.errors.UnknownNameError`),
    a weight is checked when it is set, and a change reaches the next build (``version`` counts the changes)."""

    def __init__(self, values=None):
        super().__init__(DEFAULT_WEIGHTS)
        self.version = 0
        for name, value in dict(values or {}).items():
            self[name] = value

    def __setitem__(self, name, value):
        if name not in DEFAULT_WEIGHTS:
            raise UnknownNameError(f"no task weight named {name!r}; the weights are {sorted(DEFAULT_WEIGHTS)}")
        super().__setitem__(name, _check_weight(name, value))
        self.version += 1

    def __delitem__(self, name):
        raise ParameterError(f"task weight {name!r} cannot be removed (set it to 0 to switch its task off)")

    def update(self, *args, **kwargs):
        for name, value in dict(*args, **kwargs).items():
            self[name] = value


@dataclass
class WbcConfig:
    """Weights, gains and margins of the whole-body QP (SI units).

    Gains are (stiffness 1/s^2, damping 1/s); weights are dimensionless factors on squared residuals
    (accelerations in m/s^2 or rad/s^2, forces in N). ``weights`` is a :class:`TaskWeights`: a partial dict
    takes the defaults for the rest, an unknown name is refused, and a weight changed at run time
    (``config.weights["com"] = 50``) holds from the next build on.
    """

    dt: float = 0.002
    weights: dict = field(default_factory=lambda: dict(DEFAULT_WEIGHTS))
    com_kp: float = 60.0
    com_kd: float = 15.0
    torso_kp: float = 150.0
    torso_kd: float = 25.0
    swing_kp: float = 400.0
    swing_kd: float = 40.0
    posture_kp: float = 50.0
    posture_kd: float = 10.0
    angular_momentum_kd: float = 5.0
    contact_kv: float = 10.0
    spring_kd: float = 40.0  # 1/s: the ``spring_damping`` task asks a loaded ankle spring for s_ddot = -kd s_dot
    spring_load_kp: float = 2500.0  # 1/s^2: the ``spring_load`` task's stiffness on the spring's compression error
    spring_load_kd: float = 70.0  # 1/s: ... and its damping (about 8 Hz, critically damped)
    friction_margin: float = 0.1
    friction_normal_margin: float = 0.0  # N: the pyramid's apex moved up, |f_t| <= mu (f_n - margin) (a light foot slides)
    min_normal_force: float = 2.0
    max_normal_force: float = 200.0
    torque_margin: float = 0.0
    joint_limit_horizon: float = 0.02
    use_gimbal: bool = True
    use_thrusters: bool = True
    gimbal_hold_slew: float = 0.0  # N/s: with ``References.hold_gimbals``, how fast a fan's horizontal thrust may grow
    max_thrust_fraction: float = 1.0  # in contact, the fans may carry at most this fraction of the weight
    min_collective_thrust: float = 0.0  # N: the fans' vertical thrust together at least this (as the lag allows)
    torso_yaw_share: float = 1.0  # the torso task's weight on its yaw row (base z) as a share of its roll and pitch rows'
    drive_friction_comp_nm: float = 0.0  # N m: Coulomb friction the drives are believed to have, added to each torque
    friction_observer: bool = True  # with a friction feed-forward: learn each drive's friction from the swing legs

    def __post_init__(self):
        if not (isinstance(self.drive_friction_comp_nm, (int, float)) and 0.0 <= self.drive_friction_comp_nm <= 4.0):
            raise ParameterError(f"drive_friction_comp_nm must be in [0, 4] N m, got {self.drive_friction_comp_nm!r}")
        if not (isinstance(self.torso_yaw_share, (int, float)) and 0.0 <= self.torso_yaw_share <= 1.0):
            raise ParameterError(f"torso_yaw_share must be in [0, 1], got {self.torso_yaw_share!r}")
        if not 0.0 <= self.friction_margin < 1.0:
            raise ParameterError(f"friction_margin must be in [0, 1), got {self.friction_margin!r}")
        if not (is_nonnegative_number(self.friction_normal_margin) and self.friction_normal_margin < self.max_normal_force):
            raise ParameterError(f"friction_normal_margin must be a force in [0, max_normal_force) N, got "
                                 f"{self.friction_normal_margin!r}")
        if not (math.isfinite(self.gimbal_hold_slew) and self.gimbal_hold_slew >= 0.0):
            raise ParameterError(f"gimbal_hold_slew must be >= 0 N/s, got {self.gimbal_hold_slew!r}")
        if not 0.0 <= self.torque_margin < 1.0:
            raise ParameterError(f"torque_margin must be in [0, 1), got {self.torque_margin!r}")
        if not isinstance(self.weights, TaskWeights):
            self.weights = TaskWeights(self.weights)

    def __setattr__(self, name, value):
        if name == "weights" and not isinstance(value, TaskWeights):
            value = TaskWeights(value)  # config.weights = {...}: checked, the defaults for names not given
        super().__setattr__(name, value)


@dataclass
class References:
    r"""What the QP tracks this tick (world frame, SI units).

    Attributes:
        com, com_velocity, com_acceleration: CoM reference (m, m/s, m/s^2).
        base_rotation: wanted base orientation (3 x 3); base_angular_velocity in the base frame (rad/s).
        swing: per swinging side, (position, velocity, acceleration) of its foot frame.
        posture: wanted configuration (joint entries used).
        contact: per side, contact weight alpha in [0, 1] (0 = swing foot, 1 = full contact).
        contact_rotation: per side, rotation of the contact frame (z = ground normal); None: flat ground.
        thrust_prev: per thruster, the (t_x, t_z) thrust acting now (N).
        gimbal_prev: per thruster, the gimbal's angle now (rad), or None. The gimbals are servos that turn at most
            ``thruster.gimbal_rate``, so this tick's thrust direction is kept within ``gimbal_rate dt`` of it (None:
            anywhere in the gimbal cone, as for a first tick).
        thrust_ref: per thruster, a (t_x, t_z) thrust plan to track (the MPC's), or None.
        max_thrust_fraction: this tick's cap on the fans' share of the weight with a foot down (None: the config's).
        thrust_effort: this tick's ``thrust_effort`` weight (None: the config's), e.g. lower in a flight phase.
        hold_gimbals: hold the gimbals' tilt this tick: each fan's horizontal thrust at most ``beta |t_x,prev|`` plus
            ``gimbal_hold_slew dt`` (it decays with the fan's lag and grows slowly), e.g. while one fan is left and its
            tilt would push the body.
        spring_load: per side, the force (N) its ankle spring should come to carry, or None. The spring is passive:
            a foot's load along its tarsus is the spring's ``F_0 + k s``, so it changes only as fast as the legs
            compress or relax it. The ``spring_load`` task asks for :math:`\ddot s = k_p (s^* - s) - k_d \dot s`,
            :math:`s^* = (F^* - F_0) / k` within the stroke (0, on the stop, for a load below the preload).
        force_regularization: this tick's ``force_regularization`` weight (None: the config's), e.g. higher standing
            on two feet, where an internal force between them (a squeeze) changes nothing the tasks see but what the
            pinned spring loads allow, and slides the feet.
    """

    com: np.ndarray
    com_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    com_acceleration: np.ndarray = field(default_factory=lambda: np.zeros(3))
    base_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    base_angular_velocity: np.ndarray = field(default_factory=lambda: np.zeros(3))
    swing: dict = field(default_factory=dict)
    posture: np.ndarray | None = None
    contact: dict = field(default_factory=lambda: {"left": 1.0, "right": 1.0})
    contact_rotation: dict | None = None
    thrust_prev: np.ndarray = field(default_factory=lambda: np.zeros((2, 2)))
    gimbal_prev: np.ndarray | None = None
    thrust_ref: np.ndarray | None = None
    max_thrust_fraction: float | None = None
    thrust_effort: float | None = None
    hold_gimbals: bool = False
    spring_load: dict | None = None
    force_regularization: float | None = None

    def feet_in_contact(self) -> list[int]:
        """Indices (into ``SIDES``) of the feet whose contact weight makes them active (at least
        :data:`MIN_CONTACT_WEIGHT`)."""
        contact = self.contact  # (no comprehension: it runs a few times a tick)
        feet = [0] if contact.get("left", 0.0) >= MIN_CONTACT_WEIGHT else []
        if contact.get("right", 0.0) >= MIN_CONTACT_WEIGHT:
            feet.append(1)
        return feet


@dataclass
class WbcProblem:
    """``min 1/2 x'Hx + g'x  s.t.  A x = b,  l <= C x <= u,  lb <= x <= ub``, with named row blocks.

    ``eq_rows`` and ``in_rows`` map a constraint set's name to its row slice; ``tasks`` maps a task's
    name to its ``(rows of task_rows or None, weight)``; ``task_rows`` is ``(K, k)``, the acceleration
    tasks stacked and scaled by the square root of their weights (cost ``|K dv - k|^2``); ``torque_map`` is ``(T, t0)`` with ``tau = T x + t0``; ``thrust_map``
    turns the thrust variables into commands.
    """

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    lb: np.ndarray
    ub: np.ndarray
    eq_rows: dict
    in_rows: dict
    tasks: dict
    task_rows: tuple
    torque_map: tuple
    layout: Layout
    thrust_lag: tuple  # (beta, previous magnitudes): the magnitude acting next is beta T_prev + (1 - beta) T_cmd
    G: np.ndarray | None = None  # [A; C] stacked, with bounds glo <= G x <= gup (equality rows: glo = gup)
    glo: np.ndarray | None = None
    gup: np.ndarray | None = None
    native: tuple | None = None  # (the C++ builder that wrote these buffers, them): it solves them in place
    gimbal_bounds: np.ndarray | None = None  # per fan, the [lowest, highest] gimbal angle reachable this tick (rad)


GIMBAL_WEDGE_MIN_THRUST = 0.5  # N: a fan making less is given its whole gimbal cone, not the wedge its servo reaches
BIG = 1e20  # stands for infinity in bounds (proxsuite and daqp both take it)


class WbcBuilder:
    """Builds the whole-body QP of one tick from a :class:`RobotState` and :class:`References`.

    Arrays are allocated once and written into each tick. Each row has one implementation: the rows that never
    change (thrust chords, spring stops, the thrust share) are written here at construction, and every per-tick
    row and task (the gimbal wedge a fan's servo reaches this tick included) by the compiled builder
    (``harpy_wbc/native/wbc_tick.cpp``) into the same arrays. A task written in Python
    (:class:`~harpy_wbc.wbc.task.Task`) adds its rows after them. The config is read at the first build and
    again after a weight changes.

    Raises:
        NativeBuildError: the compiled part is not installed.
        ParameterError: the model was changed in Python after loading (the compiled rows use the URDF's).
    """

    def __init__(self, robot: HarpyModel, config: WbcConfig | None = None):
        self.robot = robot
        native_tick.load(required=True)
        self._state_prototype = native_state_prototype(robot)
        self._own_state = None  # a compiled state for a caller's Python RobotState (made at its first build)
        self._native_builder = None
        self._task_layouts: dict = {}  # _task_key -> (tasks, rows): the config is read at the first build, so they keep
        self.config = config or WbcConfig()
        p = robot.params
        nv = robot.model.nv
        self.layout = Layout(nv)
        self.n = self.layout.size
        self.act_v = np.array([robot.v_index[n] for n in ACTUATED_JOINTS])
        self.act_q = np.array([robot.q_index[n] for n in ACTUATED_JOINTS])
        self.spring_v = np.array([robot.v_index[n] for n in SPRING_JOINTS])
        self.spring_q = np.array([robot.q_index[n] for n in SPRING_JOINTS])
        self.unact_v = np.concatenate([np.arange(6), self.spring_v])
        # the QP plans within what is left of the drives' peak once the friction feed-forward is added
        self.tau_max = max(p.drive.peak_torque * (1.0 - self.config.torque_margin) - self.config.drive_friction_comp_nm, 0.0)
        self.q_lower = robot.model.lowerPositionLimit[self.act_q]
        self.q_upper = robot.model.upperPositionLimit[self.act_q]
        self.v_max = robot.model.velocityLimit[self.act_v]
        self.damping = p.drive.joint_damping
        spring = p.ankle_spring
        self.spring = (spring.stiffness, spring.damping, spring.preload)
        self.spring_stroke = spring.stroke  # m
        th = p.thruster
        # the thrusters and contacts as data (read each build; the gimbal's range and rate at construction, since
        # the gimbal cone's rows are constant)
        self.thrusters = [Thruster(side, frame, th.max_thrust, th.time_constant, th.gimbal_range, th.gimbal_rate)
                          for side, frame in zip(SIDES, THRUSTER_FRAMES)]
        self.contacts = {side: Contact(side, p.contact.friction) for side in SIDES}
        self._data_key = None  # the thrusters' and contacts' revisions the compiled builder was set up with
        self.gimbal = th.gimbal_range if self.config.use_gimbal else 0.0
        self.gimbal_step = th.gimbal_rate * self.config.dt  # rad: how far a gimbal turns in one tick
        self._tan_gimbal = math.tan(self.gimbal)
        self.mass = robot.mass
        # thrust magnitude chords: angles -gamma .. gamma in 4 segments (1 segment without gimbal)
        n_seg = 4 if self.gimbal > 0 else 1
        angles = np.linspace(-self.gimbal, self.gimbal, n_seg + 1)
        self.chords = [((angles[k] + angles[k + 1]) / 2, (angles[k + 1] - angles[k]) / 2) for k in range(n_seg)]
        self._chord_cos = np.array([math.cos(half) for _, half in self.chords])
        self._chord_min = float(self._chord_cos.min())
        # fixed sizes, allocated once: G = [A; C] and its bounds, so a dense solver gets one matrix
        self.n_eq = len(self.unact_v)  # the floating base's and the springs' rows of the dynamics: equalities
        self.n_in = 6 + 2 * 5 + 2 * (2 + len(self.chords) + 1) + 2 + 1
        L = self.layout
        m_rows = self.n_eq + self.n_in
        self.G = np.zeros((m_rows, self.n))
        self.glo = np.full(m_rows, -BIG)
        self.gup = np.full(m_rows, BIG)
        self.lb = np.full(self.n, -BIG)
        self.ub = np.full(self.n, BIG)
        # the dynamics rows: unactuated (equalities) then actuated (the torque rows of C)
        self._dyn_order = np.concatenate([self.unact_v, self.act_v])
        for k, vi in enumerate(self.spring_v):
            self.G[int(np.where(self._dyn_order == vi)[0][0]), L.stop(k)] = -1.0
        self.K = np.zeros((40, nv))
        self.k = np.zeros(40)
        self.H_const = None
        self._weights_seen = None  # (the weights mapping, its version) the constant cost was built with
        self._user_tasks: dict = {}  # name -> Task (harpy_wbc.wbc.task), in the order added
        # row blocks (indices into G)
        r = self.n_eq
        self.rows = {"dynamics": slice(0, self.n_eq), "torque_limits": slice(r, r + 6)}
        r += 6
        for side in SIDES:
            self.rows[f"friction_{side}"] = slice(r, r + 5)
            r += 5
        for j, side in enumerate(SIDES):
            ts = L.thrust(j)
            self.rows[f"thrust_{side}"] = slice(r, r + 3 + len(self.chords))
            self.gup[r:r + 2] = 0.0  # the gimbal's two rows, <= 0: the cone or the wedge, written each build
            for c, (mid, _) in enumerate(self.chords):
                self.G[r + 2 + c, ts] = [math.sin(mid), math.cos(mid)]
            r += 3 + len(self.chords)
        self.rows["spring_stops"] = slice(r, r + 2)
        for k, vi in enumerate(self.spring_v):
            self.G[r + k, vi] = 1.0
        r += 2
        self.rows["thrust_share"] = slice(r, r + 1)  # sum of t_z <= fraction m g while a foot is down
        self.G[r, L.thrust(0).start + 1] = 1.0
        self.G[r, L.thrust(1).start + 1] = 1.0
        self.eq_rows = {"dynamics": slice(0, self.n_eq)}
        self.in_rows = {name: slice(sl.start - self.n_eq, sl.stop - self.n_eq) for name, sl in self.rows.items()
                        if name != "dynamics"}

    # --------------------------------------------------------------------------------------------
    def _setup_native(self) -> None:
        """Hand the C++ builder this builder's constants and buffers (once)."""
        mod = native_tick.load()
        cfg, w = self.config, self.config.weights
        c = mod.Config()
        c.act_v, c.act_q = self.act_v.tolist(), self.act_q.tolist()
        c.spring_v, c.spring_q = self.spring_v.tolist(), self.spring_q.tolist()
        c.dyn_order = self._dyn_order.tolist()
        c.tau_max = np.broadcast_to(np.asarray(self.tau_max, dtype=float), (6,)).copy()
        c.q_lower, c.q_upper, c.v_max = self.q_lower.copy(), self.q_upper.copy(), self.v_max.copy()
        c.chord_cos = self._chord_cos.copy()
        c.damping = float(self.damping)
        c.k_s, c.c_s, c.f0 = (float(x) for x in self.spring)
        c.t_max, c.beta = [th.max_thrust for th in self.thrusters], self.beta.tolist()
        c.mu_eff = [inscribed_friction(self.contacts[side].friction, cfg.friction_margin) for side in SIDES]
        c.gimbal, c.mass, c.gravity = float(self.gimbal), self.mass, GRAVITY
        for name in ("dt", "gimbal_hold_slew", "friction_normal_margin", "min_normal_force", "max_normal_force", "joint_limit_horizon", "min_collective_thrust",
                     "use_thrusters", "torso_yaw_share", "com_kp", "com_kd", "torso_kp", "torso_kd", "swing_kp", "swing_kd", "posture_kp",
                     "posture_kd", "angular_momentum_kd", "contact_kv", "spring_kd", "spring_load_kp", "spring_load_kd"):
            setattr(c, name, getattr(cfg, name))
        c.stroke = float(self.spring_stroke)
        for name in ("contact", "com", "torso", "swing", "posture", "angular_momentum", "thrust_effort",
                     "thrust_smoothness", "thrust_net_horizontal", "thrust_tracking", "spring_damping", "spring_load",
                     "force_regularization"):
            setattr(c, f"w_{name}", float(w.get(name, 0.0)))
        c.set_rows([self.rows[f"friction_{s}"].start for s in SIDES], [self.rows[f"thrust_{s}"].start for s in SIDES])
        c.row_spring, c.row_share = self.rows["spring_stops"].start, self.rows["thrust_share"].start
        c.stop_tolerance = SPRING_STOP_TOLERANCE
        c.min_contact_weight = MIN_CONTACT_WEIGHT
        c.gimbal_step, c.tan_gimbal, c.wedge_min_thrust = self.gimbal_step, self._tan_gimbal, GIMBAL_WEDGE_MIN_THRUST
        b = mod.Builder(c)
        self._data_key = self._thrusters_and_contacts()
        self._H = np.zeros_like(self.H_const)
        self._native_out = np.zeros(13)  # [t0 (6), |T_prev| (2), spare, the gimbals' reach (2 x [low, high])]
        self._native_beta = np.array(c.beta)
        self._native_refs = np.zeros(mod.REFS_SIZE)
        b.bind(self.G, self.glo, self.gup, self.lb, self.ub, self._H, self.H_const, self._g, self.K, self.k,
               self._native_out, self._native_refs)
        self._native_builder = b
        self._native_solve = (b, (self.G, self.glo, self.gup, self.lb, self.ub, self._H, self._g))
        self._native_problem: WbcProblem | None = None

    @property
    def beta(self) -> np.ndarray:
        """Each fan's lag over one tick with a constant command, ``T_next = beta T_now + (1 - beta) T_cmd`` (left,
        right). ``T_next`` is what the fan makes at the end of the tick, which is what the next measurement reads
        (using the tick's mean instead lets a cap ratchet up: the end value overshoots the mean)."""
        return np.array([th.lag_factor(self.config.dt) for th in self.thrusters])

    def _thrusters_and_contacts(self) -> tuple:
        """The revisions of what the compiled builder holds of the thrusters and contacts (a change sets it up again)."""
        (t0, t1), c = self.thrusters, self.contacts
        return t0.revision, t1.revision, c["left"].revision, c["right"].revision

    def _contact_weights(self, refs: References) -> References:
        """``refs`` with each contact's own weight (its active flag and ramp) on the planner's (a copy if any
        differs from 1)."""
        left, right = self.contacts["left"], self.contacts["right"]
        if left.settled and right.settled:
            return refs
        dt = self.config.dt
        weights = {side: contact.weight(dt) for side, contact in self.contacts.items()}
        contact = {side: refs.contact.get(side, 0.0) * weights[side] for side in SIDES}
        return dataclasses.replace(refs, contact={side: w for side, w in contact.items() if w > 0.0})

    def _task_key(self, refs: References, active) -> tuple:
        """What decides the task rows' layout: active contacts, swing feet, posture, thrust plan, net-thrust cost,
        spring loads."""
        w = self.config.weights
        loads = () if refs.spring_load is None or w.get("spring_load", 0.0) <= 0 else \
            tuple(i for i in active if SIDES[i] in refs.spring_load)
        swing = refs.swing
        return (tuple(active), tuple(side for side in SIDES if side in swing) if swing else (), refs.posture is not None,
                refs.thrust_ref is not None and w.get("thrust_tracking", 0.0) > 0,
                w.get("thrust_net_horizontal", 0.0) > 0 and bool(active), loads)

    def _layout(self, refs: References, active) -> tuple[dict, int]:
        """The ``tasks`` map of a build with these references and active contacts, and its number of task rows
        (cached per :meth:`_task_key`; both build paths use it)."""
        key = self._task_key(refs, active)
        layout = self._task_layouts.get(key)
        if layout is None:
            layout = self._task_layouts[key] = self._tasks_for(key)
        return layout

    def _tasks_for(self, key: tuple) -> tuple[dict, int]:
        """The ``tasks`` map of a build with this :meth:`_task_key`, and its number of task rows."""
        active, swing, posture, tracking, net, loads = key
        w = self.config.weights
        tasks, r = {}, 0
        for i in active:
            tasks[f"contact_{SIDES[i]}"] = (slice(r, r + 3), w["contact"])
            r += 3
        if w.get("spring_damping", 0.0) > 0:
            for i in active:
                tasks[f"spring_damping_{SIDES[i]}"] = (slice(r, r + 1), w["spring_damping"])
                r += 1
        tasks["com"] = (slice(r, r + 3), w["com"])
        tasks["torso"] = (slice(r + 3, r + 6), w["torso"])
        r += 6
        for side in swing:
            tasks[f"swing_{side}"] = (slice(r, r + 3), w["swing"])
            r += 3
        if posture:
            tasks["posture"] = (slice(r, r + 6), w["posture"])
            r += 6
        if w["angular_momentum"] > 0:
            tasks["angular_momentum"] = (slice(r, r + 3), w["angular_momentum"])
            r += 3
        for i in loads:
            tasks[f"spring_load_{SIDES[i]}"] = (slice(r, r + 1), w["spring_load"])
            r += 1
        if tracking:
            tasks["thrust_tracking"] = (None, w["thrust_tracking"])
        for name in ("thrust_effort", "thrust_smoothness", "force_regularization"):
            tasks[name] = (None, w[name])
        if net:
            tasks["thrust_net_horizontal"] = (None, w["thrust_net_horizontal"])
        return tasks, r

    def _compiled_state(self, s: RobotState):
        """The compiled state of ``s``: its own, or (for a Python :class:`RobotState`) this builder's, updated."""
        if s.native is not None:
            return s.native
        if self._own_state is None:
            self._own_state = type(self._state_prototype)(self._state_prototype)
        self._own_state.update(np.asarray(s.q, dtype=float), np.asarray(s.v, dtype=float))
        return self._own_state

    def _build_native(self, s: RobotState, refs: References) -> WbcProblem:
        """:meth:`build`'s rows, written by the compiled builder into this builder's buffers."""
        if self._native_builder is None or self._data_key != self._thrusters_and_contacts():
            self._setup_native()
        n_rows = self._native_builder.build_refs(self._compiled_state(s), refs, self.config.max_thrust_fraction,
                                                 self.thrusters[0].enabled, self.thrusters[1].enabled)
        tasks, expected = self._layout(refs, refs.feet_in_contact())
        if n_rows != expected:
            raise RuntimeError(f"the compiled builder wrote {n_rows} task rows, the layout has {expected}")
        problem = self._native_problem
        if problem is None:  # one record, refilled each tick (its arrays are the buffers, valid until the next build)
            G, glo, gup, n_eq, out = self.G, self.glo, self.gup, self.n_eq, self._native_out
            problem = self._native_problem = WbcProblem(
                H=self._H, g=self._g, A=G[:n_eq], b=glo[:n_eq], C=G[n_eq:], l=glo[n_eq:], u=gup[n_eq:], lb=self.lb,
                ub=self.ub, eq_rows=self.eq_rows, in_rows=self.in_rows, tasks=tasks, task_rows=(), torque_map=(G[n_eq:self.layout.nv], out[0:6]),
                layout=self.layout, thrust_lag=(self._native_beta, out[6:8]), G=G, glo=glo, gup=gup, native=self._native_solve,
                gimbal_bounds=out[9:13].reshape(2, 2))
        problem.tasks = tasks
        problem.task_rows = (self.K[:n_rows], self.k[:n_rows])
        return problem

    def _constant_cost(self) -> None:
        """The cost terms that do not change between ticks (diagonal regularisations)."""
        w, L, n = self.config.weights, self.layout, self.n
        H = np.zeros((n, n))
        idx = np.arange(n)
        H[idx, idx] = w["acceleration_regularization"]
        for i in range(2):
            fs = L.force(i)
            H[idx[fs], idx[fs]] += w["force_regularization"]
        for j in range(2):
            ts = L.thrust(j)
            H[idx[ts], idx[ts]] += w["thrust_effort"] + w["thrust_smoothness"]
        self.H_const = H
        self._g = np.zeros(n)
        self._g_dirty = False  # entries beyond the compiled rows' hold an added task's (zeroed before the next build)

    def build(self, s: RobotState, refs: References) -> WbcProblem:
        """The QP of one tick (see the module docstring for the formulation).

        The returned problem's arrays are the builder's own buffers, valid until the next ``build``.
        """
        w = self.config.weights
        if self.H_const is None or self._weights_seen != (id(w), w.version):
            self._refresh_weights()
        if refs.spring_load is not None:  # before the compiled build reads them
            for side, load in refs.spring_load.items():
                if side not in SIDES or not is_nonnegative_number(load):
                    raise ParameterError(f"References.spring_load needs left/right loads >= 0 N, got {side!r}: {load!r}")
        f_reg = refs.force_regularization
        if f_reg is not None and not is_nonnegative_number(f_reg):
            raise ParameterError(f"References.force_regularization must be a weight >= 0, got {f_reg!r}")
        if self._g_dirty:  # the compiled build writes only the entries its rows use; added tasks may write others
            self._g[:] = 0.0
        self._g_dirty = bool(self._user_tasks)
        refs = self._contact_weights(refs)
        problem = self._build_native(s, refs)
        return self._add_user_tasks(problem, s, refs)

    # ---- tasks by name --------------------------------------------------------------------------
    def task_names(self) -> list[str]:
        """The names :meth:`set_weight` takes: the built-in weights', then the added tasks'."""
        return [*self.config.weights, *self._user_tasks]

    def add_task(self, task) -> None:
        """Add a :class:`~harpy_wbc.wbc.task.Task` (its rows join the cost from the next build)."""
        if not isinstance(task, Task):
            raise ParameterError(f"a task needs a name, a weight and rows(state, refs, layout); got {task!r}")
        if not isinstance(task.name, str) or not task.name:
            raise ParameterError(f"a task's name must be a non-empty string, got {task.name!r}")
        if task.name in self.config.weights or task.name in self._user_tasks:
            raise ParameterError(f"the QP already has a task named {task.name!r}")
        _check_weight(task.name, task.weight)
        self._user_tasks[task.name] = task

    def remove_task(self, name: str):
        """Remove an added task by name (and return it); built-in tasks are switched off by a zero weight."""
        if name not in self._user_tasks:
            raise UnknownNameError(f"no added task named {name!r}; the added tasks are {sorted(self._user_tasks)}"
                                   + (" (a built-in task is switched off with set_weight(name, 0))"
                                      if name in self.config.weights else ""))
        return self._user_tasks.pop(name)

    def set_weight(self, name: str, weight: float) -> None:
        """Re-weight a task by name, built-in or added (from the next build on)."""
        if name in self._user_tasks:
            self._user_tasks[name].weight = _check_weight(name, weight)
        elif name in self.config.weights:
            self.config.weights[name] = weight
        else:
            raise UnknownNameError(f"no task named {name!r}; the tasks are {self.task_names()}")

    def _add_user_tasks(self, problem: WbcProblem, s: RobotState, refs: References) -> WbcProblem:
        """Add each added task's ``weight |A x - b|^2`` to the cost of this tick's problem."""
        if not self._user_tasks:
            return problem
        nv, n = self.layout.nv, self.n
        problem.tasks = dict(problem.tasks)
        for name, task in self._user_tasks.items():
            weight = _check_weight(name, task.weight)
            if weight == 0.0:
                continue
            A, b = task.rows(s, refs, self.layout)
            A, b = np.atleast_2d(np.asarray(A, dtype=float)), np.atleast_1d(np.asarray(b, dtype=float))
            if A.ndim != 2 or A.shape[1] not in (nv, n) or b.shape != (A.shape[0],):
                raise ParameterError(f"task {name!r}: rows must be A (k x {nv} or k x {n}) and b (k), got A {A.shape}"
                                     f" and b {b.shape}")
            if not (np.isfinite(A).all() and np.isfinite(b).all()):
                raise ParameterError(f"task {name!r} returned non-finite rows")
            cols = slice(0, A.shape[1])
            problem.H[cols, cols] += weight * (A.T @ A)
            problem.g[cols] -= weight * (A.T @ b)
            problem.tasks[name] = (None, weight)
        return problem

    def _refresh_weights(self) -> None:
        """Rebuild what the weights decide: the constant cost, the task maps, the C++ builder's copy."""
        self._constant_cost()
        self._task_layouts.clear()
        self._native_builder = None  # set up again at the next build, with the new weights and buffers
        w = self.config.weights
        self._weights_seen = (id(w), w.version)
