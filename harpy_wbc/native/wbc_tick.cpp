// The whole-body tick in C++: the Pinocchio state of RobotState.update and every per-tick row and task of
// WbcBuilder.build (the formulation is harpy_wbc/wbc/problem.py's module docstring), written into the Python
// builder's own numpy buffers (no copies). This is the only implementation of those rows.
// Constant rows (chord directions, the spring-stop columns, the thrust-share row) are written by the Python
// builder; only what changes per tick is written here, the gimbal wedge included. SI units, world frame.
// tests/test_native.py holds the state to Pinocchio's Python bindings and the rows to the rigid-body dynamics and
// the limits of their solutions.

#include <pinocchio/algorithm/center-of-mass.hpp>
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/parsers/urdf.hpp>
#include <pinocchio/spatial/explog.hpp>

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

extern "C" {
#include "api.h"  // DAQP, from its published source package (cmake/daqp.cmake)
}

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace py = pybind11;
namespace pin = pinocchio;

using Vec = Eigen::VectorXd;
using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Mat = Eigen::MatrixXd;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using RowMap = Eigen::Map<RowMat>;
using VecMap = Eigen::Map<Vec>;

static const double BIG = 1e20;

// ------------------------------------------------------------------------------------------------
// State: the Pinocchio quantities of (q, v) (see harpy_wbc/wbc/state.py)
struct State {
  pin::Model model;
  pin::Data data;
  int nv = 0;
  std::array<pin::FrameIndex, 2> foot_ids{}, thruster_ids{};
  pin::FrameIndex base_id = 0;
  Mat3 offset_skew = Mat3::Zero();
  Vec q, v, zero;
  // outputs (row-major where Python reads them as numpy matrices)
  RowMat M, J_com, A_g;
  Vec h;
  std::array<RowMat, 2> foot_J, foot_Jc, thruster_J;
  std::array<Vec3, 2> foot_position, foot_drift, foot_contact_drift, thruster_position;
  std::array<RowMat, 2> thruster_R;
  RowMat base_rotation;
  Vec3 base_position, com, com_velocity, com_drift;
  Eigen::Matrix<double, 6, 1> momentum, momentum_drift;
  pin::Data::Matrix6x J6;

  State(const std::string &urdf, const Vec &armature, const std::vector<std::string> &feet,
        const std::vector<std::string> &thrusters, const std::string &base, double foot_radius) {
    pin::urdf::buildModel(urdf, pin::JointModelFreeFlyer(), model, false, true);
    if (armature.size() != model.nv) throw std::invalid_argument("armature has the wrong size for the URDF's model");
    model.armature = armature;
    data = pin::Data(model);
    nv = model.nv;
    for (int i = 0; i < 2; ++i) {
      if (!model.existFrame(feet[i]) || !model.existFrame(thrusters[i]))
        throw std::invalid_argument("the URDF lacks a foot or thruster frame");
      foot_ids[i] = model.getFrameId(feet[i]);
      thruster_ids[i] = model.getFrameId(thrusters[i]);
    }
    base_id = model.getFrameId(base);
    // contact point offset d = (0, 0, -r): [d]x
    offset_skew << 0.0, foot_radius, 0.0, -foot_radius, 0.0, 0.0, 0.0, 0.0, 0.0;
    zero = Vec::Zero(nv);
    M = RowMat::Zero(nv, nv);
    J_com = RowMat::Zero(3, nv);
    A_g = RowMat::Zero(6, nv);
    h = Vec::Zero(nv);
    J6 = pin::Data::Matrix6x::Zero(6, nv);
    for (int i = 0; i < 2; ++i) {
      foot_J[i] = RowMat::Zero(3, nv);
      foot_Jc[i] = RowMat::Zero(3, nv);
      thruster_J[i] = RowMat::Zero(3, nv);
      thruster_R[i] = RowMat::Identity(3, 3);
    }
    base_rotation = RowMat::Identity(3, 3);
  }

  void update(const Eigen::Ref<const Vec> &q_in, const Eigen::Ref<const Vec> &v_in) {
    if (q_in.size() != model.nq || v_in.size() != model.nv) throw std::invalid_argument("q or v has the wrong size");
    q = q_in;
    v = v_in;
    // one kinematics pass (zero acceleration: drifts are the velocity-product terms), read by everything up to
    // the frames; the CoM and the centroidal momentum's rate reuse it (Python calls their (q, v, a) forms, which
    // redo the same pass). crba and nle come last: they leave the kinematics as they were, but nothing after
    // them relies on that.
    pin::forwardKinematics(model, data, q, v, zero);
    pin::updateFramePlacements(model, data);
    pin::computeJointJacobians(model, data);
    for (int i = 0; i < 2; ++i) {
      J6.setZero();
      pin::getFrameJacobian(model, data, foot_ids[i], pin::LOCAL_WORLD_ALIGNED, J6);
      const Eigen::Matrix<double, 6, 1> acc =
          pin::getFrameClassicalAcceleration(model, data, foot_ids[i], pin::LOCAL_WORLD_ALIGNED).toVector();
      foot_J[i] = J6.topRows<3>();
      foot_Jc[i] = J6.topRows<3>() - offset_skew * J6.bottomRows<3>();
      foot_position[i] = data.oMf[foot_ids[i]].translation();
      foot_drift[i] = acc.head<3>();
      foot_contact_drift[i] = acc.head<3>() - offset_skew * acc.tail<3>();
    }
    for (int j = 0; j < 2; ++j) {
      J6.setZero();
      pin::getFrameJacobian(model, data, thruster_ids[j], pin::LOCAL_WORLD_ALIGNED, J6);
      thruster_J[j] = J6.topRows<3>();
      thruster_R[j] = data.oMf[thruster_ids[j]].rotation();
      thruster_position[j] = data.oMf[thruster_ids[j]].translation();
    }
    base_rotation = data.oMf[base_id].rotation();
    base_position = data.oMf[base_id].translation();
    com = pin::centerOfMass(model, data, pin::ACCELERATION, true);
    com_velocity = data.vcom[0];
    com_drift = data.acom[0];
    J_com = pin::jacobianCenterOfMass(model, data, false);
    pin::computeCentroidalMomentumTimeVariation(model, data);
    momentum = data.hg.toVector();
    momentum_drift = data.dhg.toVector();
    A_g = pin::computeCentroidalMap(model, data, q);
    pin::crba(model, data, q, pin::Convention::WORLD);
    M = data.M;
    M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
    h = pin::nonLinearEffects(model, data, q, v);
  }
};

// ------------------------------------------------------------------------------------------------
// Builder: the per-tick rows of the QP (see WbcBuilder.build), written into numpy buffers bound once
struct Config {
  // indices (Pinocchio layout)
  std::vector<int> act_v, act_q, spring_v, spring_q, dyn_order;
  Vec tau_max, q_lower, q_upper, v_max, chord_cos;
  double damping = 0, k_s = 0, c_s = 0, f0 = 0, gimbal = 0, mass = 0, gravity = 9.81;
  // per thruster (left, right): the largest thrust (N) and the one-tick lag factor; per contact: the pyramid's mu
  std::array<double, 2> t_max{0.0, 0.0}, beta{0.0, 0.0}, mu_eff{0.0, 0.0};
  double dt = 0.002, gimbal_hold_slew = 0, min_normal_force = 0, max_normal_force = 0, joint_limit_horizon = 0.02;
  double friction_normal_margin = 0.0;  // N: the pyramid's apex moved up, |f_t| <= mu (f_n - margin), ramped with alpha
  double min_collective_thrust = 0.0, torso_yaw_share = 1.0;
  // the gimbal wedge: how far a servo turns in one tick (rad), tan of the gimbal range, and the least thrust (N)
  // a fan needs to be given the wedge rather than the whole cone
  double gimbal_step = 0.0, tan_gimbal = 0.0, wedge_min_thrust = 0.5;
  bool use_thrusters = true;
  double com_kp = 0, com_kd = 0, torso_kp = 0, torso_kd = 0, swing_kp = 0, swing_kd = 0, posture_kp = 0,
         posture_kd = 0, angular_momentum_kd = 0, contact_kv = 0, spring_kd = 0, spring_load_kp = 0,
         spring_load_kd = 0, stroke = 0;
  // weights (w) and their square roots (sq)
  double w_contact = 0, w_com = 0, w_torso = 0, w_swing = 0, w_posture = 0, w_angular_momentum = 0,
         w_thrust_effort = 0, w_thrust_smoothness = 0, w_thrust_net_horizontal = 0, w_thrust_tracking = 0,
         w_spring_damping = 0, w_spring_load = 0, w_force_regularization = 0;
  // row starts in G
  int row_friction[2] = {0, 0}, row_thrust[2] = {0, 0}, row_spring = 0, row_share = 0;
  double stop_tolerance = 1e-3, min_contact_weight = 1e-6;
};

// The per-tick references, packed from the References object by Builder::build_refs into the refs buffer
enum RefSlot {
  R_COM = 0, R_COM_VEL = 3, R_COM_ACC = 6, R_BASE_ROT = 9, R_BASE_W = 18, R_ALPHA = 21, R_CONTACT_ROT = 23,
  R_HAS_CONTACT_ROT = 41, R_THRUST_PREV = 43, R_THRUST_REF = 47, R_HAS_THRUST_REF = 51, R_FRACTION = 52,
  R_EFFORT = 53, R_HAS_EFFORT = 54, R_SWING = 55, R_HAS_SWING = 73, R_POSTURE = 75, R_HAS_POSTURE = 81,
  R_FAN_ENABLED = 82, R_HOLD_GIMBALS = 84, R_SPRING_LOAD = 85, R_HAS_SPRING_LOAD = 87,
  R_FORCE_REG = 89, R_HAS_FORCE_REG = 90, R_GIMBAL_PREV = 91, R_HAS_GIMBAL_PREV = 93, R_SIZE = 94
};

struct Builder {
  Config c;
  py::array_t<double> G_, glo_, gup_, lb_, ub_, H_, Hc_, g_, K_, k_, out_, refs_;
  int n = 0, nv = 0, m_rows = 0, k_rows = 0;

  // DAQP's arrays: bounds [lb; glo], [ub; gup], the constraint states, the multipliers
  Vec bu, bl, lam, lam_prev;
  std::vector<int> sense;
  bool warm_start = true, have_lam = false;
  // the dynamics' equality rows (floating base and springs) come first, then one torque row per actuated joint
  const int n_eq, n_act;

  explicit Builder(const Config &config)
      : c(config), n_eq(static_cast<int>(config.dyn_order.size() - config.act_v.size())),
        n_act(static_cast<int>(config.act_v.size())) {}

  static double *ptr(py::array_t<double> &a) { return a.mutable_data(); }

  void bind(py::array_t<double> G, py::array_t<double> glo, py::array_t<double> gup, py::array_t<double> lb,
            py::array_t<double> ub, py::array_t<double> H, py::array_t<double> H_const, py::array_t<double> g,
            py::array_t<double> K, py::array_t<double> k, py::array_t<double> out, py::array_t<double> refs) {
    auto c_contiguous = [](const py::array_t<double> &a, const char *name) {
      if (!(a.flags() & py::array::c_style)) throw std::invalid_argument(std::string(name) + " must be C-contiguous");
    };
    c_contiguous(G, "G"); c_contiguous(H, "H"); c_contiguous(H_const, "H_const"); c_contiguous(K, "K");
    G_ = G; glo_ = glo; gup_ = gup; lb_ = lb; ub_ = ub; H_ = H; Hc_ = H_const; g_ = g; K_ = K; k_ = k; out_ = out;
    refs_ = refs;
    m_rows = static_cast<int>(G.shape(0));
    n = static_cast<int>(G.shape(1));
    k_rows = static_cast<int>(K.shape(0));
    nv = static_cast<int>(K.shape(1));
    if (refs.size() < R_SIZE) throw std::invalid_argument("refs buffer too small");
    if (out.size() < 13) throw std::invalid_argument("out buffer too small");
    bu.resize(n + m_rows);
    bl.resize(n + m_rows);
    lam.resize(n + m_rows);
    lam_prev = Vec::Zero(n + m_rows);
    sense.assign(n + m_rows, 0);
  }

  // Solves the bound QP with DAQP (WbcSolver's other backends solve the same arrays) and unpacks the command.
  // x_out: the solution (n); sol: [torque (6, N m, within the drives' peak), thrust command (2, N), gimbal (2, rad,
  // within what the servo reaches this tick), largest constraint violation, DAQP iterations]. Returns DAQP's exit
  // flag (1: optimal).
  int solve(py::array_t<double> x_out, py::array_t<double> sol_out, double max_thrust, double gimbal_range) {
    if (x_out.size() != n || sol_out.size() < 12) throw std::invalid_argument("solve buffers have the wrong size");
    RowMap G(ptr(G_), m_rows, n);
    VecMap glo(ptr(glo_), m_rows), gup(ptr(gup_), m_rows), lb(ptr(lb_), n), ub(ptr(ub_), n), out(ptr(out_), out_.size());
    VecMap x(x_out.mutable_data(), n), sol(sol_out.mutable_data(), sol_out.size());
    bu.head(n) = ub;
    bu.tail(m_rows) = gup;
    bl.head(n) = lb;
    bl.tail(m_rows) = glo;
    DAQPProblem qp = {n, n + m_rows, n, ptr(H_), ptr(g_), G.data(), bu.data(), bl.data(), sense.data(), nullptr, 0, 0};
    DAQPSettings settings;
    daqp_default_settings(&settings);
    DAQPResult res;
    res.x = x.data();
    res.lam = lam.data();
    // warm start: the working set starts from the last solve's active constraints (its multipliers); a warm
    // solve that fails is repeated cold, so the answer never depends on the warm start
    for (int attempt = (warm_start && have_lam) ? 0 : 1; attempt < 2; ++attempt) {
      std::fill(sense.begin(), sense.end(), 0);
      for (int k = 0; k < n_eq; ++k) sense[n + k] = 5;  // active and immutable: an equality
      if (attempt == 0) daqp_dual_init_active(&qp, lam_prev.data());
      daqp_quadprog(&res, &qp, &settings);
      if (res.exitflag == 1) break;
    }
    have_lam = res.exitflag == 1;
    if (have_lam) lam_prev = lam;
    const Vec gx = G * x;
    double violation = 0.0;
    for (int i = 0; i < m_rows; ++i) violation = std::max(violation, std::max(glo[i] - gx[i], gx[i] - gup[i]));
    for (int i = 0; i < n; ++i) violation = std::max(violation, std::max(lb[i] - x[i], x[i] - ub[i]));
    if (!x.allFinite()) violation = NAN;
    sol.head(n_act) = (G.middleRows(n_eq, n_act) * x + out.head(n_act)).cwiseMax(-c.tau_max).cwiseMin(c.tau_max);
    for (int j = 0; j < 2; ++j) {
      const double beta = c.beta[j];
      const double tx = x[nv + 6 + 2 * j], tz = x[nv + 7 + 2 * j];
      const double magnitude = std::sqrt(tx * tx + tz * tz);
      const double command = beta < 1.0 ? (magnitude - beta * out[6 + j]) / (1.0 - beta) : magnitude;
      sol[6 + j] = std::min(std::max(command, 0.0), max_thrust);
      // a fan under 1 mN, whose direction the QP leaves free, turns toward 0 as far as its servo reaches
      const double tilt = tz > 1e-3 ? std::min(std::max(std::atan2(tx, tz), -gimbal_range), gimbal_range) : 0.0;
      sol[8 + j] = std::min(std::max(tilt, out[9 + 2 * j]), out[10 + 2 * j]);
    }
    sol[10] = violation;
    sol[11] = res.iter;
    return res.exitflag;
  }

  // References (harpy_wbc.wbc.problem.References) read straight from the Python object into the refs buffer
  static void read(py::handle h, double *out, py::ssize_t n, const char *name) {
    auto a = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(h);
    if (!a || a.size() != n) throw std::invalid_argument(std::string("References.") + name + " has the wrong size");
    std::copy(a.data(), a.data() + n, out);
  }

  int build_refs(const State &s, py::handle refs, double default_fraction, bool fan_left, bool fan_right) {
    double *r = ptr(refs_);
    static const char *sides[2] = {"left", "right"};
    read(refs.attr("com"), r + R_COM, 3, "com");
    read(refs.attr("com_velocity"), r + R_COM_VEL, 3, "com_velocity");
    read(refs.attr("com_acceleration"), r + R_COM_ACC, 3, "com_acceleration");
    read(refs.attr("base_rotation"), r + R_BASE_ROT, 9, "base_rotation");
    read(refs.attr("base_angular_velocity"), r + R_BASE_W, 3, "base_angular_velocity");
    const py::dict contact = refs.attr("contact");
    const py::object rotations = refs.attr("contact_rotation");
    const py::dict swing = refs.attr("swing");
    for (int i = 0; i < 2; ++i) {
      const py::str side(sides[i]);
      r[R_ALPHA + i] = contact.contains(side) ? py::cast<double>(contact[side]) : 0.0;
      r[R_HAS_CONTACT_ROT + i] = 0.0;
      if (!rotations.is_none()) {
        const py::dict rot = rotations;
        if (rot.contains(side)) {
          read(rot[side], r + R_CONTACT_ROT + 9 * i, 9, "contact_rotation");
          r[R_HAS_CONTACT_ROT + i] = 1.0;
        }
      }
      r[R_HAS_SWING + i] = 0.0;
      if (swing.contains(side)) {
        const py::sequence pva = swing[side];
        for (int k = 0; k < 3; ++k) read(pva[k], r + R_SWING + 9 * i + 3 * k, 3, "swing");
        r[R_HAS_SWING + i] = 1.0;
      }
    }
    read(refs.attr("thrust_prev"), r + R_THRUST_PREV, 4, "thrust_prev");
    const py::object thrust_ref = refs.attr("thrust_ref");
    r[R_HAS_THRUST_REF] = thrust_ref.is_none() ? 0.0 : 1.0;
    if (!thrust_ref.is_none()) read(thrust_ref, r + R_THRUST_REF, 4, "thrust_ref");
    const py::object fraction = refs.attr("max_thrust_fraction");
    r[R_FRACTION] = fraction.is_none() ? default_fraction : py::cast<double>(fraction);
    const py::object effort = refs.attr("thrust_effort");
    r[R_HAS_EFFORT] = effort.is_none() ? 0.0 : 1.0;
    if (!effort.is_none()) r[R_EFFORT] = py::cast<double>(effort);
    const py::object force_reg = refs.attr("force_regularization");
    r[R_HAS_FORCE_REG] = force_reg.is_none() ? 0.0 : 1.0;
    if (!force_reg.is_none()) r[R_FORCE_REG] = py::cast<double>(force_reg);
    const py::object posture = refs.attr("posture");
    r[R_HAS_POSTURE] = posture.is_none() ? 0.0 : 1.0;
    if (!posture.is_none()) {
      auto q = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(posture);
      if (!q || q.size() != s.model.nq) throw std::invalid_argument("References.posture has the wrong size");
      for (int a = 0; a < 6; ++a) r[R_POSTURE + a] = q.data()[c.act_q[a]];
    }
    r[R_HOLD_GIMBALS] = py::cast<bool>(refs.attr("hold_gimbals")) ? 1.0 : 0.0;
    const py::object gimbal_prev = refs.attr("gimbal_prev");
    r[R_HAS_GIMBAL_PREV] = gimbal_prev.is_none() ? 0.0 : 1.0;
    if (!gimbal_prev.is_none()) read(gimbal_prev, r + R_GIMBAL_PREV, 2, "gimbal_prev");
    const py::object loads = refs.attr("spring_load");
    for (int i = 0; i < 2; ++i) {
      r[R_HAS_SPRING_LOAD + i] = 0.0;
      if (loads.is_none()) continue;
      const py::dict load = loads;
      const py::str side(sides[i]);
      if (load.contains(side)) {
        r[R_SPRING_LOAD + i] = py::cast<double>(load[side]);
        r[R_HAS_SPRING_LOAD + i] = 1.0;
      }
    }
    r[R_FAN_ENABLED] = fan_left ? 1.0 : 0.0;
    r[R_FAN_ENABLED + 1] = fan_right ? 1.0 : 0.0;
    return build(s);
  }

  // The gimbal rows of each fan. A thrust t = |t| (sin th, cos th) has th <= hi where cos(hi) t_x - sin(hi) t_z <= 0,
  // and th >= lo where -cos(lo) t_x + sin(lo) t_z <= 0 (t_z >= 0). From the servo's angle now (gimbal_prev) it
  // reaches [prev - step, prev + step] within the range; a fan making at least wedge_min_thrust gets that wedge,
  // otherwise the whole cone |t_x| <= tan(gamma) t_z (a fan at rest has no direction to keep, and a wedge around a
  // zero thrust leaves the solver a degenerate sliver). The reach goes to out[9..12] for the command.
  void gimbal_wedge(RowMap &G, VecMap &out, const double *r, const double *mags) const {
    const double gamma = c.gimbal;
    for (int j = 0; j < 2; ++j) {
      double lo = -gamma, hi = gamma;
      if (r[R_HAS_GIMBAL_PREV] > 0.5 && gamma != 0.0) {
        const double p = r[R_GIMBAL_PREV + j];
        const double prev = std::isfinite(p) ? std::min(std::max(p, -gamma), gamma) : 0.0;
        lo = std::max(prev - c.gimbal_step, -gamma);
        hi = std::min(prev + c.gimbal_step, gamma);
      }
      out[9 + 2 * j] = lo;
      out[10 + 2 * j] = hi;
      const int row = c.row_thrust[j], col = nv + 6 + 2 * j;
      if ((lo != -gamma || hi != gamma) && mags[j] >= c.wedge_min_thrust) {
        G(row, col) = std::cos(hi);
        G(row, col + 1) = -std::sin(hi);
        G(row + 1, col) = -std::cos(lo);
        G(row + 1, col + 1) = std::sin(lo);
      } else {
        G(row, col) = 1.0;
        G(row, col + 1) = -c.tan_gimbal;
        G(row + 1, col) = -1.0;
        G(row + 1, col + 1) = -c.tan_gimbal;
      }
    }
  }

  // returns the number of task rows written into K, k; out = [t0 (6), |T_prev| (2), spare, per fan the gimbal
  // angles its servo reaches this tick (low, high: 4, rad)]
  int build(const State &s) {
    RowMap G(ptr(G_), m_rows, n), H(ptr(H_), n, n), K(ptr(K_), k_rows, nv);
    const RowMap Hc(ptr(Hc_), n, n);
    VecMap glo(ptr(glo_), m_rows), gup(ptr(gup_), m_rows), lb(ptr(lb_), n), ub(ptr(ub_), n), g(ptr(g_), n),
        kk(ptr(k_), k_rows), out(ptr(out_), out_.size());
    const double *r = refs_.data();
    const auto &q = s.q;
    const auto &v = s.v;

    // ---- dynamics rows: M dv - Jc^T f - B t - E lambda = tau_p - h (+ tau on the actuated rows)
    Vec rhs = -s.h;
    for (int k = 0; k < 2; ++k) rhs[c.spring_v[k]] -= c.f0 + c.k_s * q[c.spring_q[k]] + c.c_s * v[c.spring_v[k]];
    for (int a = 0; a < 6; ++a) rhs[c.act_v[a]] -= c.damping * v[c.act_v[a]];
    Eigen::Matrix<double, Eigen::Dynamic, 2> B[2];
    for (int j = 0; j < 2; ++j) {
      B[j].resize(nv, 2);
      B[j].col(0) = s.thruster_J[j].transpose() * s.thruster_R[j].col(0);
      B[j].col(1) = s.thruster_J[j].transpose() * s.thruster_R[j].col(2);
    }
    for (int row = 0; row < 14; ++row) {
      const int o = c.dyn_order[row];
      G.row(row).head(nv) = s.M.row(o);
      for (int i = 0; i < 2; ++i)
        for (int col = 0; col < 3; ++col) G(row, nv + 3 * i + col) = -s.foot_Jc[i](col, o);
      for (int j = 0; j < 2; ++j)
        for (int col = 0; col < 2; ++col) G(row, nv + 6 + 2 * j + col) = -B[j](o, col);
      const double value = rhs[o];
      if (row < 8) {
        glo[row] = gup[row] = value;
      } else {
        const double t0 = -value;
        out[row - 8] = t0;
        glo[row] = -c.tau_max[row - 8] - t0;
        gup[row] = c.tau_max[row - 8] - t0;
      }
    }

    // ---- friction pyramids and normal-force ramps
    lb.setConstant(-BIG);
    ub.setConstant(BIG);
    bool active[2] = {false, false};
    Mat3 contact_R[2];
    for (int i = 0; i < 2; ++i) {
      double alpha = r[R_ALPHA + i];
      alpha = alpha < c.min_contact_weight ? 0.0 : (alpha > 1.0 ? 1.0 : alpha);
      const int fr = c.row_friction[i];
      const int fs = nv + 3 * i;
      contact_R[i] = r[R_HAS_CONTACT_ROT + i] > 0.5
                         ? Mat3(Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(r + R_CONTACT_ROT + 9 * i))
                         : Mat3::Identity();
      G.block(fr, fs, 5, 3).setZero();
      if (alpha > 0.0) {
        active[i] = true;
        const Vec3 t1 = contact_R[i].col(0), t2 = contact_R[i].col(1), nrm = contact_R[i].col(2);
        const double mu = c.mu_eff[i];
        G.block(fr, fs, 1, 3) = (t1 - mu * nrm).transpose();
        G.block(fr + 1, fs, 1, 3) = (-t1 - mu * nrm).transpose();
        G.block(fr + 2, fs, 1, 3) = (t2 - mu * nrm).transpose();
        G.block(fr + 3, fs, 1, 3) = (-t2 - mu * nrm).transpose();
        G.block(fr + 4, fs, 1, 3) = nrm.transpose();
        for (int k = 0; k < 4; ++k) { glo[fr + k] = -BIG; gup[fr + k] = -mu * c.friction_normal_margin * alpha; }
        glo[fr + 4] = alpha * c.min_normal_force;
        gup[fr + 4] = alpha * c.max_normal_force;
      } else {
        for (int k = 0; k < 5; ++k) { glo[fr + k] = -BIG; gup[fr + k] = BIG; }
        for (int k = 0; k < 3; ++k) lb[fs + k] = ub[fs + k] = 0.0;
      }
    }
    const bool any_active = active[0] || active[1];

    // ---- thrust: reachable magnitude (spin-up lag), one way
    const auto &beta = c.beta;
    double prev[2][2], mags[2];
    for (int j = 0; j < 2; ++j) {
      prev[j][0] = r[R_THRUST_PREV + 2 * j];
      prev[j][1] = r[R_THRUST_PREV + 2 * j + 1];
      mags[j] = std::sqrt(prev[j][0] * prev[j][0] + prev[j][1] * prev[j][1]);
      out[6 + j] = mags[j];
    }
    const int n_ch = static_cast<int>(c.chord_cos.size());
    for (int j = 0; j < 2; ++j) {
      const int tr = c.row_thrust[j];
      const int ts = nv + 6 + 2 * j;
      for (int ch = 0; ch < n_ch; ++ch) gup[tr + 2 + ch] = (beta[j] * mags[j] + (1.0 - beta[j]) * c.t_max[j]) * c.chord_cos[ch];
      if (mags[j] > 1e-6) {
        G(tr + 2 + n_ch, ts) = prev[j][0] / mags[j];
        G(tr + 2 + n_ch, ts + 1) = prev[j][1] / mags[j];
      } else {
        G(tr + 2 + n_ch, ts) = 0.0;
        G(tr + 2 + n_ch, ts + 1) = 1.0;
      }
      glo[tr + 2 + n_ch] = (c.use_thrusters && r[R_FAN_ENABLED + j] > 0.5) ? beta[j] * mags[j] : -BIG;
      lb[ts + 1] = 0.0;
      if (c.gimbal == 0.0) {
        lb[ts] = ub[ts] = 0.0;
      } else if (r[R_HOLD_GIMBALS] > 0.5) {  // the tilt held: it decays with the lag, grows at most at the slew
        const double x = beta[j] * std::abs(prev[j][0]) + c.gimbal_hold_slew * c.dt + 1e-6;
        lb[ts] = -x;
        ub[ts] = x;
      }
      if (!c.use_thrusters || r[R_FAN_ENABLED + j] < 0.5) lb[ts] = ub[ts] = lb[ts + 1] = ub[ts + 1] = 0.0;
    }
    gimbal_wedge(G, out, r, mags);

    // ---- ankle springs on their preload stop
    for (int k = 0; k < 2; ++k) {
      const bool on_stop = q[c.spring_q[k]] < c.stop_tolerance;
      glo[c.row_spring + k] = on_stop ? 0.0 : -BIG;
      gup[c.row_spring + k] = (on_stop && !active[k]) ? 0.0 : BIG;
      lb[nv + 10 + k] = 0.0;
      ub[nv + 10 + k] = on_stop ? BIG : 0.0;
    }

    // ---- the fans' share of the weight (never below what the spin-down lag leaves)
    double floor = 0.0;  // the collective t_z of the spin-down along the previous directions (see WbcBuilder.build)
    for (int j = 0; j < 2; ++j)
      if (mags[j] > 1e-6 && r[R_FAN_ENABLED + j] > 0.5) floor += beta[j] * prev[j][1];
    const double fraction = r[R_FRACTION];
    const double cap = std::max(fraction * c.mass * c.gravity, floor * 1.0001 + 1e-9);
    gup[c.row_share] = any_active ? cap : BIG;
    if (c.min_collective_thrust > 0) {
      const double chord_min = c.chord_cos.minCoeff();
      double reach = 0.0;
      for (int j = 0; j < 2; ++j)
        if (r[R_FAN_ENABLED + j] > 0.5) reach += (beta[j] * mags[j] + (1.0 - beta[j]) * c.t_max[j]) * chord_min;
      glo[c.row_share] = std::min(std::min(c.min_collective_thrust, 0.98 * reach), 0.98 * gup[c.row_share]);
    } else {
      glo[c.row_share] = -BIG;
    }

    // ---- joint limits through acceleration bounds
    const double hz = c.joint_limit_horizon;
    for (int a = 0; a < 6; ++a) {
      const double qa = q[c.act_q[a]], va = v[c.act_v[a]];
      const double a_lo = std::max(2.0 * (c.q_lower[a] - qa - va * hz) / (hz * hz), (-c.v_max[a] - va) / c.dt);
      const double a_hi = std::min(2.0 * (c.q_upper[a] - qa - va * hz) / (hz * hz), (c.v_max[a] - va) / c.dt);
      lb[c.act_v[a]] = std::min(a_lo, a_hi);
      ub[c.act_v[a]] = a_hi;
    }

    // ---- tasks on the accelerations, stacked: rows K (scaled by sqrt(w)), targets k
    int row = 0;
    const double sq_contact = std::sqrt(c.w_contact);
    for (int i = 0; i < 2; ++i) {
      if (!active[i]) continue;
      K.middleRows(row, 3) = sq_contact * s.foot_Jc[i];
      const Vec3 vc = s.foot_Jc[i] * v;
      const Vec3 normal = contact_R[i].col(2);
      const Vec3 vt = vc - normal.dot(vc) * normal;
      kk.segment<3>(row) = sq_contact * (-s.foot_contact_drift[i] - c.contact_kv * vt);
      row += 3;
    }
    if (c.w_spring_damping > 0) {
      const double sq = std::sqrt(c.w_spring_damping);
      for (int i = 0; i < 2; ++i) {
        if (!active[i]) continue;
        const int vi = c.spring_v[i];
        K.row(row).setZero();
        K(row, vi) = sq;
        kk[row] = sq * (-c.spring_kd * v[vi]);
        row += 1;
      }
    }
    {
      const Eigen::Map<const Vec3> ref(r + R_COM), ref_v(r + R_COM_VEL), ref_a(r + R_COM_ACC);
      const Vec3 a_com = ref_a + c.com_kp * (ref - s.com) + c.com_kd * (ref_v - s.com_velocity);
      const double sq = std::sqrt(c.w_com);
      K.middleRows(row, 3) = sq * s.J_com;
      kk.segment<3>(row) = sq * (a_com - s.com_drift);
      row += 3;
    }
    {
      const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R_ref(r + R_BASE_ROT);
      const Mat3 R_base = s.base_rotation;
      const Vec3 err = pin::log3(Mat3(R_ref.transpose() * R_base));
      const Eigen::Map<const Vec3> w_ref(r + R_BASE_W);
      const double sq = std::sqrt(c.w_torso);
      K.middleRows(row, 3).setZero();
      for (int a = 0; a < 3; ++a) K(row + a, 3 + a) = sq;
      kk.segment<3>(row) = sq * (-c.torso_kp * err + c.torso_kd * (w_ref - v.segment<3>(3)));
      if (c.torso_yaw_share != 1.0) {  // a softer yaw (WbcConfig.torso_yaw_share)
        const double f = std::sqrt(c.torso_yaw_share);
        K(row + 2, 5) *= f;
        kk(row + 2) *= f;
      }
      row += 3;
    }
    for (int i = 0; i < 2; ++i) {
      if (r[R_HAS_SWING + i] < 0.5) continue;
      const Eigen::Map<const Vec3> p_ref(r + R_SWING + 9 * i), v_ref(r + R_SWING + 9 * i + 3),
          a_ref(r + R_SWING + 9 * i + 6);
      const Vec3 a_des = a_ref + c.swing_kp * (p_ref - s.foot_position[i]) + c.swing_kd * (v_ref - s.foot_J[i] * v);
      const double sq = std::sqrt(c.w_swing);
      K.middleRows(row, 3) = sq * s.foot_J[i];
      kk.segment<3>(row) = sq * (a_des - s.foot_drift[i]);
      row += 3;
    }
    if (r[R_HAS_POSTURE] > 0.5) {
      const double sq = std::sqrt(c.w_posture);
      K.middleRows(row, 6).setZero();
      for (int a = 0; a < 6; ++a) {
        K(row + a, c.act_v[a]) = sq;
        kk[row + a] = sq * (c.posture_kp * (r[R_POSTURE + a] - q[c.act_q[a]]) - c.posture_kd * v[c.act_v[a]]);
      }
      row += 6;
    }
    if (c.w_angular_momentum > 0) {
      const double sq = std::sqrt(c.w_angular_momentum);
      K.middleRows(row, 3) = sq * s.A_g.bottomRows<3>();
      kk.segment<3>(row) = sq * (-c.angular_momentum_kd * s.momentum.tail<3>() - s.momentum_drift.tail<3>());
      row += 3;
    }
    if (c.w_spring_load > 0) {  // a loaded foot's spring compressed toward the load asked for (WbcBuilder.build)
      const double sq = std::sqrt(c.w_spring_load);
      for (int i = 0; i < 2; ++i) {
        if (!active[i] || r[R_HAS_SPRING_LOAD + i] < 0.5) continue;
        const int vi = c.spring_v[i], qi = c.spring_q[i];
        const double target = std::min(std::max((r[R_SPRING_LOAD + i] - c.f0) / c.k_s, 0.0), c.stroke);
        K.row(row).setZero();
        K(row, vi) = sq;
        kk[row] = sq * (c.spring_load_kp * (target - q[qi]) - c.spring_load_kd * v[vi]);
        row += 1;
      }
    }

    // ---- cost
    H = Hc;
    const auto Kr = K.topRows(row);
    H.topLeftCorner(nv, nv).noalias() += Kr.transpose() * Kr;
    g.head(nv).noalias() = -(Kr.transpose() * kk.head(row));
    const int t0i = nv + 6;
    for (int a = 0; a < 4; ++a) g[t0i + a] = -c.w_thrust_smoothness * r[R_THRUST_PREV + a];
    if (r[R_HAS_EFFORT] > 0.5)
      for (int a = 0; a < 4; ++a) H(t0i + a, t0i + a) += r[R_EFFORT] - c.w_thrust_effort;
    if (r[R_HAS_FORCE_REG] > 0.5)
      for (int a = 0; a < 6; ++a) H(nv + a, nv + a) += r[R_FORCE_REG] - c.w_force_regularization;
    if (r[R_HAS_THRUST_REF] > 0.5 && c.w_thrust_tracking > 0) {
      for (int a = 0; a < 4; ++a) {
        H(t0i + a, t0i + a) += c.w_thrust_tracking;
        g[t0i + a] -= c.w_thrust_tracking * r[R_THRUST_REF + a];
      }
    }
    if (c.w_thrust_net_horizontal > 0 && any_active) {
      const double wh = c.w_thrust_net_horizontal;
      H(t0i, t0i) += wh;
      H(t0i + 2, t0i + 2) += wh;
      H(t0i, t0i + 2) += wh;
      H(t0i + 2, t0i) += wh;
      if (r[R_HAS_THRUST_REF] > 0.5) {  // toward the plan's net horizontal force
        const double net = r[R_THRUST_REF] + r[R_THRUST_REF + 2];
        g[t0i] -= wh * net;
        g[t0i + 2] -= wh * net;
      }
    }
    return row;
  }
};

void bind_measurement_check(py::module_ &m);  // measurement_check.cpp

// ------------------------------------------------------------------------------------------------
PYBIND11_MODULE(_wbc_tick, m) {
  bind_measurement_check(m);
  m.doc() = "harpy_wbc's whole-body tick in C++ (Pinocchio state and QP build); see harpy_wbc.native";
  m.attr("REFS_SIZE") = static_cast<int>(R_SIZE);
  auto ref = py::return_value_policy::reference_internal;
  py::class_<State>(m, "State")
      .def(py::init<const std::string &, const Vec &, const std::vector<std::string> &, const std::vector<std::string> &,
                    const std::string &, double>())
      .def(py::init<const State &>(), "a copy of a state (the model parsed once, a Data of its own)")
      .def("update", &State::update, py::arg("q"), py::arg("v"))
      .def_property_readonly("nq", [](const State &s) { return s.model.nq; })
      .def_property_readonly("nv", [](const State &s) { return s.model.nv; })
      .def_readonly("M", &State::M, ref)
      .def_readonly("h", &State::h, ref)
      .def_readonly("J_com", &State::J_com, ref)
      .def_readonly("A_g", &State::A_g, ref)
      .def_readonly("com", &State::com, ref)
      .def_readonly("com_velocity", &State::com_velocity, ref)
      .def_readonly("com_drift", &State::com_drift, ref)
      .def_readonly("momentum", &State::momentum, ref)
      .def_readonly("momentum_drift", &State::momentum_drift, ref)
      .def_readonly("base_rotation", &State::base_rotation, ref)
      .def_readonly("base_position", &State::base_position, ref)
      .def("foot_J", [](State &s, int i) -> RowMat & { return s.foot_J.at(i); }, ref)
      .def("foot_Jc", [](State &s, int i) -> RowMat & { return s.foot_Jc.at(i); }, ref)
      .def("foot_position", [](State &s, int i) -> Vec3 & { return s.foot_position.at(i); }, ref)
      .def("foot_drift", [](State &s, int i) -> Vec3 & { return s.foot_drift.at(i); }, ref)
      .def("foot_contact_drift", [](State &s, int i) -> Vec3 & { return s.foot_contact_drift.at(i); }, ref)
      .def("thruster_J", [](State &s, int j) -> RowMat & { return s.thruster_J.at(j); }, ref)
      .def("thruster_R", [](State &s, int j) -> RowMat & { return s.thruster_R.at(j); }, ref)
      .def("thruster_position", [](State &s, int j) -> Vec3 & { return s.thruster_position.at(j); }, ref);

  py::class_<Config>(m, "Config")
      .def(py::init<>())
#define FIELD(name) .def_readwrite(#name, &Config::name)
      FIELD(act_v) FIELD(act_q) FIELD(spring_v) FIELD(spring_q) FIELD(dyn_order) FIELD(tau_max) FIELD(q_lower)
      FIELD(q_upper) FIELD(v_max) FIELD(chord_cos) FIELD(damping) FIELD(k_s) FIELD(c_s) FIELD(f0) FIELD(t_max)
      FIELD(gimbal) FIELD(beta) FIELD(mu_eff) FIELD(mass) FIELD(gravity) FIELD(dt) FIELD(gimbal_hold_slew) FIELD(friction_normal_margin) FIELD(min_normal_force) FIELD(max_normal_force)
      FIELD(joint_limit_horizon) FIELD(min_collective_thrust) FIELD(torso_yaw_share) FIELD(use_thrusters) FIELD(com_kp)
      FIELD(com_kd) FIELD(torso_kp) FIELD(torso_kd) FIELD(swing_kp) FIELD(swing_kd) FIELD(posture_kp) FIELD(posture_kd)
      FIELD(angular_momentum_kd) FIELD(contact_kv) FIELD(spring_kd) FIELD(spring_load_kp)
      FIELD(spring_load_kd) FIELD(stroke) FIELD(w_spring_load) FIELD(w_contact) FIELD(w_com) FIELD(w_torso)
      FIELD(w_swing) FIELD(w_posture) FIELD(w_angular_momentum) FIELD(w_thrust_effort) FIELD(w_thrust_smoothness)
      FIELD(w_thrust_net_horizontal) FIELD(w_thrust_tracking) FIELD(w_spring_damping) FIELD(w_force_regularization) FIELD(row_spring)
      FIELD(row_share) FIELD(stop_tolerance) FIELD(min_contact_weight) FIELD(gimbal_step) FIELD(tan_gimbal)
      FIELD(wedge_min_thrust)
#undef FIELD
      .def("set_rows", [](Config &c, std::array<int, 2> friction, std::array<int, 2> thrust) {
        c.row_friction[0] = friction[0]; c.row_friction[1] = friction[1];
        c.row_thrust[0] = thrust[0]; c.row_thrust[1] = thrust[1];
      });

  py::class_<Builder>(m, "Builder")
      .def(py::init<const Config &>())
      .def("bind", &Builder::bind)
      .def("build_refs", &Builder::build_refs, py::arg("state"), py::arg("refs"), py::arg("default_fraction"),
           py::arg("fan_left"), py::arg("fan_right"))
      .def_readwrite("warm_start", &Builder::warm_start)
      .def("solve", &Builder::solve, py::arg("x"), py::arg("solution"), py::arg("max_thrust"), py::arg("gimbal_range"));
}
