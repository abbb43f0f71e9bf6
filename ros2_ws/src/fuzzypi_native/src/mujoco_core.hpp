// The MuJoCo plant's loop (fuzzypi_sim.mujoco_world.MujocoWorld with compiled=True): its physics
// steps under the servos and its read-out of a control step, the twins of MujocoWorld's Python
// methods (_physics_step, _update_damping, _torso_twist, _measure's engine part, _contacts and
// fuzzypi_sim.balance), which stay the tests' oracle: the same operations in the same order, so
// the same doubles.
//
// MuJoCo's functions come from the libmujoco that the Python package `mujoco` has loaded (this
// module does not link it, so importing fuzzypi_native never needs MuJoCo); its structs from the
// headers of the same release (mujoco_api() refuses another library version).
#pragma once

#include <mujoco/mujoco.h>

#include <vector>

#include "plant_core.hpp"

namespace fuzzypi {

struct MujocoApi {
  void (*step)(const mjModel*, mjData*);
  void (*forward)(const mjModel*, mjData*);
  void (*full_m)(const mjModel*, const mjData*, mjtNum*);
  void (*contact_force)(const mjModel*, const mjData*, int, mjtNum*);
};

// MuJoCo's functions of the loaded library; throws std::runtime_error naming the cause when it
// is not loaded or is another release than the headers'.
const MujocoApi& mujoco_api();

struct MujocoTables {
  std::vector<int> qpos, dof;     // each movable joint's qpos and dof address (model order)
  std::vector<int> mass_block;    // the dofs of the servos' implicit damping block
  int torso = 0, ee = 0, root = 0;  // body ids: torso, end effector, the torso's root body
  std::vector<int> upper_body;    // body ids of the upper body (momentum)
  std::vector<int> feet;          // body ids of the feet (foot_links order)
  std::vector<double> soles;      // per foot, its sole's 4 corners (x, y, z) in its body frame
  int floor = 0;                  // the floor's geom id
  double foot_contact_force = 0;  // [N] a foot carrying more is in the support polygon
};

struct MujocoReadOut {
  double v[3], w[3];              // the torso origin's velocity, its angular velocity (world)
  double origin[3], quat[4], r[9];  // torso origin, quaternion (x, y, z, w), rotation
  double momentum[3], ee[3], cop[3];
  std::vector<double> forces;     // per foot [N]
  std::vector<double> polygon;    // (x, y) pairs of the support polygon
};

class MujocoPlant {
 public:
  MujocoPlant(const mjModel* m, mjData* d, ServoCore* servo, MujocoTables t);
  // The servos' implicit damping at this posture, from the inertia mj_forward left.
  void update_damping();
  // The push on the torso's centre of mass: force from physics step `first` to `last`.
  void set_push(long first, long last, const double force[3]);
  // Physics steps i in [first, last) under the arm command; q, qd, tau: the joints after the
  // last one and its torques.
  void physics_steps(const double* cmd, long first, long last, double* q, double* qd,
                     double* tau);
  // The settle (MujocoWorld._settle after the placing): `steps` physics steps under a zero arm
  // command, the damping refreshed (after mj_forward) at the start of every `period` of them; no
  // push. q, qd, tau as physics_steps leaves them (tau untouched without a step).
  void settle(long steps, int period, double* q, double* qd, double* tau);
  // mj_forward, then the control step's read-out.
  void forward_read_out(MujocoReadOut& out);
  int n() const { return int(t_.qpos.size()); }
  int n_arm() const { return servo_->n_arm(); }
  int n_feet() const { return int(t_.feet.size()); }

 private:
  const MujocoApi& api_;
  const mjModel* m_;
  mjData* d_;
  ServoCore* servo_;
  MujocoTables t_;
  long push_first_ = -1, push_last_ = -1;
  double push_force_[3] = {0, 0, 0};
  void read_joints();
  void joints_to(double* q, double* qd) const;  // the last read joints, out
  void physics_step(const double* cmd, double* tau);
  std::vector<double> q_, qd_, full_m_, m_u_, com_, rot_, v_, w_, mass_, inertia_, corners_;
};

}  // namespace fuzzypi
