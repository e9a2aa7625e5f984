// The measurement gate's bounds check (harpy_wbc/estimation/measurement_gate.py): one pass over a sample's arrays
// that names the first field no real state of the robot can take. Python holds the bounds' values and the
// messages; this returns a code. SI units.

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>

#include <cmath>

namespace py = pybind11;

namespace {

using Vec = Eigen::VectorXd;
using Ref = Eigen::Ref<const Vec>;

// what is wrong with a sample (the order is the order of the checks)
enum Problem {
  OK = 0, WRONG_SIZE, NONFINITE_STATE, NOT_UNIT_QUATERNION, JOINT_BEYOND_RANGE, VELOCITY_TOO_HIGH, NONFINITE_RPY,
  NONFINITE_GYRO, NONFINITE_ACCEL, THRUST_OUT_OF_RANGE, LEFT_FORCE, RIGHT_FORCE
};

struct MeasurementBounds {
  Vec lower, upper;  // joint readings (rad, m), the URDF's range widened by the gate's margin
  double max_thrust, max_base_speed, max_base_rate, max_joint_rate, max_foot_force, quaternion_tolerance;

  int check(double t, const Ref &q, const Ref &v, const Ref &rpy, const Ref &gyro, const Ref &accel,
            const Ref &thrust, const Ref &f_left, const Ref &f_right) const {
    const long nj = lower.size();
    if (q.size() != nj + 7 || v.size() != nj + 6) return WRONG_SIZE;
    if (!std::isfinite(t) || !q.allFinite() || !v.allFinite()) return NONFINITE_STATE;
    if (std::abs(q.segment<4>(3).norm() - 1.0) > quaternion_tolerance) return NOT_UNIT_QUATERNION;
    for (long i = 0; i < nj; ++i)
      if (!(lower[i] <= q[7 + i] && q[7 + i] <= upper[i])) return JOINT_BEYOND_RANGE;
    if (v.head<3>().squaredNorm() > max_base_speed * max_base_speed ||
        v.segment<3>(3).squaredNorm() > max_base_rate * max_base_rate || v.tail(nj).cwiseAbs().maxCoeff() > max_joint_rate)
      return VELOCITY_TOO_HIGH;
    if (!rpy.allFinite()) return NONFINITE_RPY;
    if (!gyro.allFinite()) return NONFINITE_GYRO;
    if (!accel.allFinite()) return NONFINITE_ACCEL;
    for (long j = 0; j < thrust.size(); ++j)
      if (!(-1.0 <= thrust[j] && thrust[j] <= max_thrust)) return THRUST_OUT_OF_RANGE;  // a NaN fails both
    const double f2 = max_foot_force * max_foot_force;
    if (f_left.size() != 3 || !(f_left.squaredNorm() <= f2)) return LEFT_FORCE;
    if (f_right.size() != 3 || !(f_right.squaredNorm() <= f2)) return RIGHT_FORCE;
    return OK;
  }
};

}  // namespace

void bind_measurement_check(py::module_ &m) {
  py::class_<MeasurementBounds>(m, "MeasurementBounds")
      .def(py::init([](const Vec &lower, const Vec &upper, double max_thrust, double max_base_speed, double max_base_rate,
                       double max_joint_rate, double max_foot_force, double quaternion_tolerance) {
             if (lower.size() != upper.size()) throw std::invalid_argument("lower and upper differ in size");
             return MeasurementBounds{lower, upper, max_thrust, max_base_speed, max_base_rate, max_joint_rate,
                                      max_foot_force, quaternion_tolerance};
           }),
           py::arg("lower"), py::arg("upper"), py::arg("max_thrust"), py::arg("max_base_speed"), py::arg("max_base_rate"),
           py::arg("max_joint_rate"), py::arg("max_foot_force"), py::arg("quaternion_tolerance"))
      .def("check", &MeasurementBounds::check, py::arg("t"), py::arg("q"), py::arg("v"), py::arg("rpy"), py::arg("gyro"),
           py::arg("accel"), py::arg("thrust"), py::arg("f_left"), py::arg("f_right"),
           "0 when the sample is within bounds, else the code of the first problem found");
}
