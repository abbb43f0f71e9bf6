// See mujoco_core.hpp. Each block names the Python it mirrors (fuzzypi_sim.mujoco_world).
#include "mujoco_core.hpp"

#include <dlfcn.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

namespace fuzzypi {

namespace {

template <typename F>
F symbol(void* lib, const char* name) {
  void* p = dlsym(lib, name);
  if (p == nullptr) throw std::runtime_error(std::string("libmujoco has no ") + name);
  return reinterpret_cast<F>(p);
}

MujocoApi load_api() {
  const int v = mjVERSION_HEADER;
  const std::string soname = "libmujoco.so." + std::to_string(v / 1000000) + "." +
                             std::to_string(v / 1000 % 1000) + "." + std::to_string(v % 1000);
  void* lib = dlopen(soname.c_str(), RTLD_NOW | RTLD_NOLOAD);
  if (lib == nullptr)
    throw std::runtime_error(soname + " is not loaded: import mujoco (the release of the headers "
                             "fuzzypi_native was built with) first");
  const int loaded = symbol<int (*)()>(lib, "mj_version")();
  if (loaded != v)
    throw std::runtime_error("libmujoco " + std::to_string(loaded) + " is loaded, fuzzypi_native "
                             "was built for " + std::to_string(v) + ": run make setup");
  return MujocoApi{symbol<decltype(MujocoApi::step)>(lib, "mj_step"),
                   symbol<decltype(MujocoApi::forward)>(lib, "mj_forward"),
                   symbol<decltype(MujocoApi::full_m)>(lib, "mj_fullM"),
                   symbol<decltype(MujocoApi::contact_force)>(lib, "mj_contactForce")};
}

void check(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("MujocoPlant: " + what);
}

}  // namespace

const MujocoApi& mujoco_api() {
  static const MujocoApi api = load_api();
  return api;
}

MujocoPlant::MujocoPlant(const mjModel* m, mjData* d, ServoCore* servo, MujocoTables t)
    : api_(mujoco_api()), m_(m), d_(d), servo_(servo), t_(std::move(t)) {
  const int n = int(t_.qpos.size());
  check(servo_->n() == n && int(t_.dof.size()) == n, "one qpos and dof address per servo joint");
  for (int j = 0; j < n; ++j)
    check(t_.qpos[j] >= 0 && t_.qpos[j] < m_->nq && t_.dof[j] >= 0 && t_.dof[j] < m_->nv,
          "joint address out of range");
  check(int(t_.mass_block.size()) == servo_->n_implicit(), "one dof per implicit joint");
  for (int dof : t_.mass_block) check(dof >= 0 && dof < m_->nv, "mass block dof out of range");
  auto body = [&](int b) { return b >= 0 && b < m_->nbody; };
  check(body(t_.torso) && body(t_.ee) && body(t_.root), "body id out of range");
  for (int b : t_.upper_body) check(body(b), "upper-body id out of range");
  for (int b : t_.feet) check(body(b), "foot id out of range");
  check(t_.soles.size() == 12 * t_.feet.size(), "4 corners (x, y, z) per foot");
  check(t_.floor >= 0 && t_.floor < m_->ngeom, "floor geom id out of range");
  q_.assign(n, 0.0);
  qd_.assign(n, 0.0);
  full_m_.assign(size_t(m_->nv) * m_->nv, 0.0);
  m_u_.assign(t_.mass_block.size() * t_.mass_block.size(), 0.0);
  const size_t ub = t_.upper_body.size();
  com_.assign(3 * ub, 0.0);
  rot_.assign(9 * ub, 0.0);
  v_.assign(3 * ub, 0.0);
  w_.assign(3 * ub, 0.0);
  mass_.assign(ub, 0.0);
  inertia_.assign(3 * ub, 0.0);
}

void MujocoPlant::update_damping() {  // _update_damping
  api_.full_m(m_, d_, full_m_.data());
  const size_t u = t_.mass_block.size(), nv = size_t(m_->nv);
  for (size_t i = 0; i < u; ++i)
    for (size_t j = 0; j < u; ++j)
      m_u_[i * u + j] = full_m_[size_t(t_.mass_block[i]) * nv + size_t(t_.mass_block[j])];
  if (!servo_->set_mass_block(m_u_.data()))
    throw std::invalid_argument("set_mass_block: M_u + dt D is singular or not finite");
}

void MujocoPlant::set_push(long first, long last, const double force[3]) {
  push_first_ = first;
  push_last_ = last;
  for (int k = 0; k < 3; ++k) push_force_[k] = force[k];
}

void MujocoPlant::read_joints() {  // _read_joints
  for (int j = 0; j < n(); ++j) {
    q_[j] = d_->qpos[t_.qpos[j]];
    qd_[j] = d_->qvel[t_.dof[j]];
  }
}

void MujocoPlant::joints_to(double* q, double* qd) const {
  for (int j = 0; j < n(); ++j) {
    q[j] = q_[j];
    qd[j] = qd_[j];
  }
}

void MujocoPlant::physics_step(const double* cmd, double* tau) {  // _physics_step
  servo_->torque(q_.data(), qd_.data(), cmd, tau);
  for (int j = 0; j < n(); ++j) d_->qfrc_applied[t_.dof[j]] = tau[j];
  api_.step(m_, d_);
  read_joints();
}

void MujocoPlant::physics_steps(const double* cmd, long first, long last, double* q, double* qd,
                                double* tau) {  // step's loop
  double* push = d_->xfrc_applied + 6 * t_.torso;
  read_joints();  // the joints' last read state: what the data holds
  for (long i = first; i < last; ++i) {
    if (i == push_first_)
      for (int k = 0; k < 3; ++k) push[k] = push_force_[k];
    else if (i == push_last_)
      for (int k = 0; k < 3; ++k) push[k] = 0.0;
    physics_step(cmd, tau);
  }
  joints_to(q, qd);
}

void MujocoPlant::settle(long steps, int period, double* q, double* qd, double* tau) {
  const std::vector<double> zero(size_t(n_arm()), 0.0);
  read_joints();
  for (long i = 0; i < steps; ++i) {
    if (i % period == 0) {
      api_.forward(m_, d_);  // the inertia at this posture
      update_damping();
    }
    physics_step(zero.data(), tau);
  }
  joints_to(q, qd);
}

void MujocoPlant::forward_read_out(MujocoReadOut& out) {
  api_.forward(m_, d_);
  const mjData* d = d_;
  const mjModel* m = m_;
  // _torso_twist: the velocity of the point subtree_com[root] moving with the body, moved to
  // the body's origin
  const int b = t_.torso;
  const double* sc = d->subtree_com + 3 * t_.root;
  {
    const double* c = d->cvel + 6 * b;
    const double wx = c[0], wy = c[1], wz = c[2], vx = c[3], vy = c[4], vz = c[5];
    const double dx = d->xpos[3 * b] - sc[0], dy = d->xpos[3 * b + 1] - sc[1],
                 dz = d->xpos[3 * b + 2] - sc[2];
    out.v[0] = vx + (wy * dz - wz * dy);
    out.v[1] = vy + (wz * dx - wx * dz);
    out.v[2] = vz + (wx * dy - wy * dx);
    out.w[0] = wx;
    out.w[1] = wy;
    out.w[2] = wz;
  }
  // _measure: the upper body's links, v = cvel[3:] + cross(w, com - subtree_com[root])
  const int ub = int(t_.upper_body.size());
  for (int i = 0; i < ub; ++i) {
    const int k = t_.upper_body[i];
    const double* c = d->cvel + 6 * k;
    double* com = &com_[3 * i];
    double* w = &w_[3 * i];
    for (int a = 0; a < 3; ++a) {
      com[a] = d->xipos[3 * k + a];
      w[a] = c[a];
    }
    for (int a = 0; a < 9; ++a) rot_[9 * i + a] = d->ximat[9 * k + a];
    const double b0 = com[0] - sc[0], b1 = com[1] - sc[1], b2 = com[2] - sc[2];
    v_[3 * i] = c[3] + (w[1] * b2 - w[2] * b1);
    v_[3 * i + 1] = c[4] + (w[2] * b0 - w[0] * b2);
    v_[3 * i + 2] = c[5] + (w[0] * b1 - w[1] * b0);
    mass_[i] = m->body_mass[k];
    for (int a = 0; a < 3; ++a) inertia_[3 * i + a] = m->body_inertia[3 * k + a];
  }
  for (int a = 0; a < 3; ++a) out.origin[a] = d->xpos[3 * b + a];
  momentum_about(ub, out.origin, mass_.data(), inertia_.data(), com_.data(), rot_.data(),
                 v_.data(), w_.data(), out.momentum);
  const double* wxyz = d->xquat + 4 * b;
  out.quat[0] = wxyz[1];
  out.quat[1] = wxyz[2];
  out.quat[2] = wxyz[3];
  out.quat[3] = wxyz[0];
  for (int a = 0; a < 9; ++a) out.r[a] = d->xmat[9 * b + a];
  for (int a = 0; a < 3; ++a) out.ee[a] = d->xpos[3 * t_.ee + a];
  // _contacts and balance.centre_of_pressure: every active robot-floor contact, in order
  const int feet = n_feet();
  out.forces.assign(feet, 0.0);
  double total = 0.0, mx = 0.0, my = 0.0, mz = 0.0;
  mjtNum f6[6];
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& c = d->contact[i];
    const int g1 = c.geom[0], g2 = c.geom[1];
    if (c.efc_address < 0 || (g1 != t_.floor && g2 != t_.floor)) continue;
    api_.contact_force(m, d, i, f6);
    const double fn = f6[0];
    const int body = m->geom_bodyid[g1 == t_.floor ? g2 : g1];
    total += fn;
    mx += fn * c.pos[0];
    my += fn * c.pos[1];
    mz += fn * c.pos[2];
    for (int f = 0; f < feet; ++f)
      if (t_.feet[f] == body) {
        out.forces[f] += fn;
        break;
      }
  }
  if (total > 0) {
    out.cop[0] = mx / total;
    out.cop[1] = my / total;
    out.cop[2] = mz / total;
  } else {
    out.cop[0] = out.cop[1] = out.cop[2] = std::numeric_limits<double>::quiet_NaN();
  }
  // balance.support_polygon: the soles' corners of the feet in contact, then their hull
  corners_.clear();
  for (int f = 0; f < feet; ++f) {
    if (!(out.forces[f] > t_.foot_contact_force)) continue;
    const double* p = d->xpos + 3 * t_.feet[f];
    const double* r = d->xmat + 9 * t_.feet[f];
    for (int k = 0; k < 4; ++k) {
      const double* s = &t_.soles[12 * f + 3 * k];
      corners_.push_back(p[0] + r[0] * s[0] + r[1] * s[1] + r[2] * s[2]);
      corners_.push_back(p[1] + r[3] * s[0] + r[4] * s[1] + r[5] * s[2]);
    }
  }
  out.polygon = convex_hull(corners_.data(), int(corners_.size() / 2));
}

}  // namespace fuzzypi
