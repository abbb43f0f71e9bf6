// The plant's bookkeeping that runs on every physics or control step, the same on every engine:
// the joint servos (fuzzypi_sim.servo.ServoReference), the upper-body angular momentum
// (fuzzypi_sim.momentum.momentum_about) and the support polygon (fuzzypi_sim.balance). Each is the
// twin of its Python reference, which stays the tests' oracle.
#pragma once

#include <vector>

namespace fuzzypi {

struct ServoTables {
  std::vector<double> kp, q0, damping;        // per movable joint
  std::vector<int> arm;                       // the arm joints' positions among the movable
  std::vector<double> ki, integral_limit;     // per arm joint
  std::vector<double> effort_limit;           // per movable joint
  std::vector<int> implicit;                  // the joints whose damping is implicit (sorted)
  double dt = 0.0;                            // the physics step [s]
};

// The servos of every movable joint (fuzzypi_sim.servo): the arm's PI velocity loops with
// clamped integrators, every other joint's PD hold, the implicit upper-body damping.
class ServoCore {
 public:
  explicit ServoCore(ServoTables t);
  int n() const { return int(t_.kp.size()); }
  int n_arm() const { return int(t_.arm.size()); }
  int n_implicit() const { return int(t_.implicit.size()); }
  // D_eff's implicit block D (M_u + dt D)^-1 M_u from the upper-body mass block M_u (row-major,
  // n_implicit() x n_implicit()); false (D_eff unchanged) if M_u + dt D is singular.
  bool set_mass_block(const double* m_u);
  // tau of one physics step at (q, qd) under the arm command; advances the integrators.
  void torque(const double* q, const double* qd, const double* cmd, double* tau);
  std::vector<double>& integral() { return integral_; }
  const std::vector<double>& damping_eff() const { return d_eff_; }

 private:
  ServoTables t_;
  std::vector<double> d_eff_;  // n x n, row-major
  std::vector<double> integral_, error_, a_, x_;
  std::vector<int> is_arm_;    // -1, or the joint's position among the arm joints
};

// sum_i R_i diag(I_i) R_i^T w_i + (c_i - p) x (m_i v_i) over n bodies (momentum_about).
void momentum_about(int n, const double* point, const double* mass, const double* inertia,
                    const double* com, const double* rot, const double* v, const double* w,
                    double out[3]);

// The rotation matrix (row-major) of a quaternion (x, y, z, w), as PyBullet's
// getMatrixFromQuaternion computes it (b3Matrix3x3::setRotation): normalised by 2 / |q|^2.
void rotation_from_quaternion(const double q[4], double r[9]);

// Counter-clockwise convex hull of 2-D points (Andrew's monotone chain, as
// fuzzypi_sim.balance.convex_hull): xy holds n (x, y) pairs; the hull's pairs are returned.
std::vector<double> convex_hull(const double* xy, int n);

}  // namespace fuzzypi
