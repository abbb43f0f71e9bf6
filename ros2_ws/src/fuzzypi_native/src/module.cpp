// Python bindings (nanobind) of the compiled control step: fuzzypi_native._native.
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/array.h>
#include <nanobind/stl/vector.h>

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "controller_core.hpp"
#include "ik_core.hpp"
#include "mujoco_core.hpp"
#include "plant_core.hpp"
#include "trig.hpp"

namespace nb = nanobind;
using In = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using Out = nb::ndarray<nb::numpy, double>;
using Mut = nb::ndarray<double, nb::c_contig, nb::device::cpu>;

namespace {

Out array(const double* data, size_t n0, size_t n1 = 0) {
  const size_t size = n1 ? n0 * n1 : n0;
  double* buf = new double[size];
  for (size_t i = 0; i < size; ++i) buf[i] = data[i];
  nb::capsule owner(buf, [](void* p) noexcept { delete[] static_cast<double*>(p); });
  if (n1) {
    size_t shape[2] = {n0, n1};
    return Out(buf, 2, shape, owner);
  }
  size_t shape[1] = {n0};
  return Out(buf, 1, shape, owner);
}

void need(const In& a, size_t size, const char* what) {
  if (a.size() != size)
    throw std::invalid_argument(std::string(what) + ": expected " + std::to_string(size) +
                                " values, got " + std::to_string(a.size()));
}

bool finite(const double* v, size_t n) {
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(v[i])) return false;
  return true;
}

nb::tuple floats(const double* v, int n) {
  PyObject* t = PyTuple_New(n);
  for (int i = 0; i < n; ++i) PyTuple_SET_ITEM(t, i, PyFloat_FromDouble(v[i]));
  return nb::steal<nb::tuple>(t);
}

// A PyBullet answer (a tuple or list of tuples or lists of floats) read without a Python loop.
PyObject* fast(PyObject* seq, Py_ssize_t size, const char* what) {
  if (!PyTuple_Check(seq) && !PyList_Check(seq))
    throw nb::type_error((std::string(what) + ": expected a tuple or list").c_str());
  if (PySequence_Fast_GET_SIZE(seq) < size)
    throw std::invalid_argument(std::string(what) + ": expected at least " +
                                std::to_string(size) + " items");
  return seq;
}

double number(PyObject* seq, Py_ssize_t i) {
  const double v = PyFloat_AsDouble(PySequence_Fast_GET_ITEM(seq, i));
  if (v == -1.0 && PyErr_Occurred()) throw nb::python_error();
  return v;
}

// out[i, :width] = rows[i][field][:width] for i < n; width 0: out[i] = rows[i][field].
void columns(PyObject* rows, Py_ssize_t n, Py_ssize_t field, Py_ssize_t width, double* out,
             const char* what) {
  fast(rows, n, what);
  for (Py_ssize_t i = 0; i < n; ++i) {
    PyObject* row = fast(PySequence_Fast_GET_ITEM(rows, i), field + 1, what);
    if (width == 0) {
      out[i] = number(row, field);
      continue;
    }
    PyObject* cell = fast(PySequence_Fast_GET_ITEM(row, field), width, what);
    for (Py_ssize_t d = 0; d < width; ++d) out[i * width + d] = number(cell, d);
  }
}

void shaped(const Mut& a, size_t size, const char* what) {
  if (a.size() != size)
    throw std::invalid_argument(std::string(what) + ": expected " + std::to_string(size) +
                                " values, got " + std::to_string(a.size()));
}

double item(nb::handle seq, int i) { return PyFloat_AsDouble(PyTuple_GET_ITEM(seq.ptr(), i)); }

void vec3(nb::handle seq, double out[3]) {
  for (int d = 0; d < 3; ++d) out[d] = item(seq, d);
}

fuzzypi::FuzzyEngineSpec engine(nb::tuple spec) {
  // (s peaks, s-dot peaks, kp table, ki table, product)
  fuzzypi::FuzzyEngineSpec e;
  auto copy = [](nb::handle seq, double* out, size_t n) {
    std::vector<double> v = nb::cast<std::vector<double>>(seq);
    if (v.size() != n) throw std::invalid_argument("fuzzy engine: wrong table size");
    for (size_t i = 0; i < n; ++i) out[i] = v[i];
  };
  copy(spec[0], e.s_peaks, fuzzypi::kSets);
  copy(spec[1], e.s_dot_peaks, fuzzypi::kSets);
  copy(spec[2], e.kp, fuzzypi::kSets * fuzzypi::kSets);
  copy(spec[3], e.ki, fuzzypi::kSets * fuzzypi::kSets);
  e.product = nb::cast<bool>(spec[4]);
  return e;
}

// (s membership, s-dot membership, 25 rule strengths) of one engine's inference.
nb::tuple diagnostics(const fuzzypi::Inference& r) {
  double ms[fuzzypi::kSets] = {}, md[fuzzypi::kSets] = {}, w[25] = {};
  ms[r.s.i] = r.s.lo;
  ms[r.s.i + 1] = r.s.hi;
  md[r.s_dot.i] = r.s_dot.lo;
  md[r.s_dot.i + 1] = r.s_dot.hi;
  w[r.k] = r.w[0];
  w[r.k + 1] = r.w[1];
  w[r.k + 5] = r.w[2];
  w[r.k + 6] = r.w[3];
  return nb::make_tuple(floats(ms, 5), floats(md, 5), floats(w, 25));
}

// IKSolver.solve's tuple (qdot, status, condition number, singularity scale, scale, saturated
// joints, T), or None for an input IKSolver's checks refuse (they name the cause).
nb::object solved(fuzzypi::IKCore& self, const double* q, const double* x, size_t m, double dt) {
  if (!finite(q, self.n()) || !finite(x, m) || !std::isfinite(dt) || !(dt > 0.0) ||
      int(m) != self.task_dim())
    return nb::none();
  fuzzypi::IKOut o;
  self.solve(q, x, dt, o);
  PyObject* sat = PyTuple_New(o.n_saturated);
  for (int i = 0; i < o.n_saturated; ++i)
    PyTuple_SET_ITEM(sat, i, PyLong_FromLong(o.saturated[i]));
  return nb::make_tuple(array(o.qdot, self.n()), o.status, o.condition_number,
                        o.singularity_scale, o.scale, nb::steal(sat), array(&o.T[0][0], 4, 4));
}

}  // namespace

NB_MODULE(_native, m) {
  m.doc() =
      "The compiled control step of fuzzypi (IK and Fuzzy-PI) and the plant's bookkeeping; see "
      "fuzzypi_native.";
  // Solvers and controllers held by modules (a test's constants) live until the interpreter
  // ends, which nanobind would report as leaks.
  nb::set_leak_warnings(false);

  m.def("svd", [](In J) {
    if (J.ndim() != 2 || J.shape(0) < 1 || J.shape(0) > size_t(fuzzypi::kMaxTask) ||
        J.shape(1) < 1 || J.shape(1) > size_t(fuzzypi::kMaxJoints))
      throw std::invalid_argument("svd: a 1..6 x 1..16 matrix");
    fuzzypi::Jacobian a;
    a.m = int(J.shape(0));
    a.k = int(J.shape(1));
    for (int i = 0; i < a.m; ++i)
      for (int j = 0; j < a.k; ++j) a.a[i][j] = J.data()[i * a.k + j];
    fuzzypi::Svd s;
    fuzzypi::jacobi_svd(a, s, true);
    double U[fuzzypi::kMaxTask * fuzzypi::kMaxTask], Vt[fuzzypi::kMaxTask * fuzzypi::kMaxJoints];
    for (int i = 0; i < s.m; ++i)
      for (int j = 0; j < s.r; ++j) U[i * s.r + j] = s.U[i][j];
    for (int i = 0; i < s.r; ++i)
      for (int j = 0; j < s.k; ++j) Vt[i * s.k + j] = s.Vt[i][j];
    return nb::make_tuple(array(U, s.m, s.r), array(s.s, s.r), array(Vt, s.r, s.k));
  });

  m.def("sin_cos", [](double x) {
    double s, c;
    fuzzypi::sin_cos(x, &s, &c);
    return nb::make_tuple(s, c);
  });

  m.def("matrix_from_pose",
        [](std::array<double, 3> position, std::array<double, 4> quaternion) -> nb::object {
          double T[4][4];
          if (!fuzzypi::pose_matrix(position.data(), quaternion.data(), T))
            return nb::none();  // the caller names what is wrong
          return nb::cast(array(&T[0][0], 4, 4));
        });

  m.def("limit_acceleration", [](In qdot, In last, In limits, double dt) {
    const size_t n = qdot.size();
    if (n > size_t(fuzzypi::kMaxJoints)) throw std::invalid_argument("at most 16 joints");
    need(last, n, "last");
    need(limits, n, "limits");
    double out[fuzzypi::kMaxJoints];
    const bool limited =
        fuzzypi::limit_acceleration(qdot.data(), last.data(), limits.data(), dt, int(n), out);
    return nb::make_tuple(array(out, n), limited);
  });

  nb::class_<fuzzypi::IKCore>(m, "IKCore")
      .def("__init__",
           [](fuzzypi::IKCore* self, In A, In B, In W, In P, In M, In lower, In upper, In vmax,
              In mid, In inv_rng, bool full_pose, bool truncated, double threshold,
              double damping, double jla_gain, double jla_p, double singularity_lower,
              double singularity_upper, double probe_step) {
             const size_t n = lower.size();
             if (n < 1 || n > size_t(fuzzypi::kMaxJoints))
               throw std::invalid_argument("IKCore: 1 to 16 joints");
             need(A, 16 * n, "A");
             need(B, 16 * n, "B");
             need(W, 3 * n, "W");
             need(P, 3 * n, "P");
             need(M, 16, "M");
             for (const In* a : {&upper, &vmax, &mid, &inv_rng}) need(*a, n, "limits");
             fuzzypi::IKParams c{full_pose, truncated, threshold, damping,
                                 jla_gain, jla_p, singularity_lower, singularity_upper,
                                 probe_step};
             new (self) fuzzypi::IKCore(int(n), A.data(), B.data(), W.data(), P.data(),
                                        M.data(), lower.data(), upper.data(), vmax.data(),
                                        mid.data(), inv_rng.data(), c);
           })
      .def("fk",
           [](fuzzypi::IKCore& self, In q) {
             need(q, self.n(), "q");
             double T[4][4];
             self.fk(q.data(), T);
             return array(&T[0][0], 4, 4);
           })
      .def("fk_world",
           [](fuzzypi::IKCore& self, In q, In T_world_base) {
             need(q, self.n(), "q");
             need(T_world_base, 16, "T_world_base");
             double T[4][4], W[4][4];
             self.fk(q.data(), T);
             const double* B = T_world_base.data();
             for (int i = 0; i < 4; ++i)
               for (int j = 0; j < 4; ++j) {
                 double acc = 0.0;
                 for (int l = 0; l < 4; ++l) acc += B[4 * i + l] * T[l][j];
                 W[i][j] = acc;
               }
             return array(&W[0][0], 4, 4);
           })
      .def("solve",
           [](fuzzypi::IKCore& self, In q, In x, double dt) -> nb::object {
             need(q, self.n(), "q");
             if (x.size() > size_t(fuzzypi::kMaxTask)) return nb::none();
             return solved(self, q.data(), x.data(), x.size(), dt);
           })
      // x-dot given in world axes (linear; angular) and turned into the base's (eq. 5's frame)
      .def("solve_world",
           [](fuzzypi::IKCore& self, In q, In T_world_base, std::array<double, 3> linear,
              std::array<double, 3> angular, double dt) -> nb::object {
             need(q, self.n(), "q");
             need(T_world_base, 16, "T_world_base");
             const double* T = T_world_base.data();
             double x[6];
             for (int i = 0; i < 3; ++i) {  // R^T v: world -> base axes
               x[i] = T[i] * linear[0] + T[4 + i] * linear[1] + T[8 + i] * linear[2];
               x[3 + i] = T[i] * angular[0] + T[4 + i] * angular[1] + T[8 + i] * angular[2];
             }
             return solved(self, q.data(), x, self.task_dim(), dt);
           });

  nb::class_<fuzzypi::ControllerCore>(m, "ControllerCore")
      .def("__init__",
           [](fuzzypi::ControllerCore* self, std::vector<double> times,
              std::vector<double> offsets, bool fuzzy, std::vector<double> kp,
              std::vector<double> ki, int anti_windup, double back_calculation_gain,
              double integral_limit, double speed_limit, bool feedforward, int error_signal,
              int momentum_signal, double momentum_filter_tau, nb::tuple x, nb::tuple z) {
             if (kp.size() != 3 || ki.size() != 3)
               throw std::invalid_argument("ControllerCore: kp and ki need 3 values");
             fuzzypi::ControllerParams c;
             c.times = std::move(times);
             c.offsets = std::move(offsets);
             c.fuzzy = fuzzy;
             for (int d = 0; d < 3; ++d) {
               c.kp[d] = kp[d];
               c.ki[d] = ki[d];
             }
             c.anti_windup = fuzzypi::AntiWindup(anti_windup);
             c.back_calculation_gain = back_calculation_gain;
             c.integral_limit = integral_limit;
             c.speed_limit = speed_limit;
             c.feedforward = feedforward;
             c.error_signal = fuzzypi::ErrorSignal(error_signal);
             c.momentum_signal = fuzzypi::MomentumSignal(momentum_signal);
             c.momentum_filter_tau = momentum_filter_tau;
             c.x = engine(x);
             c.z = engine(z);
             new (self) fuzzypi::ControllerCore(std::move(c));
           })
      // step(stamp, x (3-tuple), h_y, base: controllers._Memory or None) -> the fields of
      // controllers.Law: (t0, start, tau, desired, error, integral, error_change, s_dot, kp,
      // ki, feedforward, command, saturated, diagnostics (x, z) or None).
      .def("step", [](const fuzzypi::ControllerCore& self, double stamp, nb::tuple x,
                      double h_y, nb::object base) {
        double xv[3];
        vec3(x, xv);
        fuzzypi::Memory mem;
        const bool first = base.is_none();
        if (!first) {
          mem.stamp = item(base, 0);
          mem.t0 = item(base, 1);
          vec3(base[2], mem.start);
          vec3(base[3], mem.position);
          vec3(base[4], mem.error);
          vec3(base[5], mem.integral);
          mem.momentum = item(base, 6);
          mem.s_dot = item(base, 7);
        }
        fuzzypi::ControlStepOut r;
        self.step(first ? nullptr : &mem, stamp, xv, h_y, r);
        PyObject* sat = PyTuple_New(3);
        for (int d = 0; d < 3; ++d)
          PyTuple_SET_ITEM(sat, d,
                           PyBool_FromLong(std::fabs(r.command[d]) < std::fabs(r.raw[d])));
        nb::object diag = nb::none();
        if (self.params().fuzzy) diag = nb::make_tuple(diagnostics(r.x), diagnostics(r.z));
        PyObject* out = PyTuple_New(14);
        PyObject* items[14] = {
            PyFloat_FromDouble(r.t0),      floats(r.start, 3).release().ptr(),
            PyFloat_FromDouble(r.tau),     floats(r.desired, 3).release().ptr(),
            floats(r.error, 3).release().ptr(), floats(r.integral, 3).release().ptr(),
            floats(r.error_change, 3).release().ptr(), PyFloat_FromDouble(r.s_dot),
            floats(r.kp, 3).release().ptr(), floats(r.ki, 3).release().ptr(),
            floats(r.feedforward, 3).release().ptr(), floats(r.command, 3).release().ptr(),
            sat, diag.release().ptr()};
        for (int i = 0; i < 14; ++i) PyTuple_SET_ITEM(out, i, items[i]);
        return nb::steal<nb::tuple>(out);
      }, nb::arg("stamp"), nb::arg("x"), nb::arg("h_y"), nb::arg("base").none());

  nb::class_<fuzzypi::ServoCore>(m, "ServoCore")
      .def("__init__",
           [](fuzzypi::ServoCore* self, std::vector<double> kp, std::vector<double> q0,
              std::vector<double> damping, std::vector<int> arm, std::vector<double> ki,
              std::vector<double> integral_limit, std::vector<double> effort_limit,
              std::vector<int> implicit, double dt) {
             fuzzypi::ServoTables t{std::move(kp),    std::move(q0),
                                    std::move(damping), std::move(arm),
                                    std::move(ki),    std::move(integral_limit),
                                    std::move(effort_limit), std::move(implicit),
                                    dt};
             new (self) fuzzypi::ServoCore(std::move(t));
           },
           nb::arg("kp"), nb::arg("q0"), nb::arg("damping"), nb::arg("arm"), nb::arg("ki"),
           nb::arg("integral_limit"), nb::arg("effort_limit"), nb::arg("implicit"),
           nb::arg("dt"))
      .def("set_mass_block",
           [](fuzzypi::ServoCore& self, In m_u) {
             const size_t u = size_t(self.n_implicit());
             need(m_u, u * u, "m_u");
             if (!self.set_mass_block(m_u.data()))
               throw std::invalid_argument("set_mass_block: M_u + dt D is singular or not finite");
           })
      // torque(q, qd, cmd, out): out[:] = tau of one physics step; the integrators advance.
      .def("torque",
           [](fuzzypi::ServoCore& self, In q, In qd, In cmd, Mut out) {
             const size_t n = size_t(self.n());
             need(q, n, "q");
             need(qd, n, "qd");
             need(cmd, size_t(self.n_arm()), "cmd");
             if (out.size() != n) throw std::invalid_argument("out: one value per joint");
             self.torque(q.data(), qd.data(), cmd.data(), out.data());
           })
      .def_prop_rw(
          "integral",
          // a copy (nb::object: a property would otherwise tie the array to the core)
          [](fuzzypi::ServoCore& self) -> nb::object {
            return nb::cast(array(self.integral().data(), self.integral().size()));
          },
          [](fuzzypi::ServoCore& self, In v) {
            need(v, self.integral().size(), "integral");
            for (size_t i = 0; i < v.size(); ++i) self.integral()[i] = v.data()[i];
          })
      .def_prop_ro("damping_eff", [](const fuzzypi::ServoCore& self) -> nb::object {
        return nb::cast(array(self.damping_eff().data(), self.n(), self.n()));
      });

  // fuzzypi_sim.mujoco_world's loop (MujocoWorld with compiled=True); model and data are the
  // `mujoco` package's MjModel and MjData, which the plant keeps alive.
  nb::class_<fuzzypi::MujocoPlant>(m, "MujocoPlant")
      .def("__init__",
           [](fuzzypi::MujocoPlant* self, nb::handle model, nb::handle data,
              fuzzypi::ServoCore& servo, std::vector<int> qpos, std::vector<int> dof,
              std::vector<int> mass_block, int torso, int ee, int root,
              std::vector<int> upper_body, std::vector<int> feet, std::vector<double> soles,
              int floor, double foot_contact_force) {
             auto address = [](nb::handle h) {
               return reinterpret_cast<void*>(nb::cast<uintptr_t>(h.attr("_address")));
             };
             fuzzypi::MujocoTables t;
             t.qpos = std::move(qpos);
             t.dof = std::move(dof);
             t.mass_block = std::move(mass_block);
             t.torso = torso;
             t.ee = ee;
             t.root = root;
             t.upper_body = std::move(upper_body);
             t.feet = std::move(feet);
             t.soles = std::move(soles);
             t.floor = floor;
             t.foot_contact_force = foot_contact_force;
             new (self) fuzzypi::MujocoPlant(static_cast<const mjModel*>(address(model)),
                                             static_cast<mjData*>(address(data)), &servo,
                                             std::move(t));
           },
           nb::arg("model"), nb::arg("data"), nb::arg("servo"), nb::arg("qpos"), nb::arg("dof"),
           nb::arg("mass_block"), nb::arg("torso"), nb::arg("ee"), nb::arg("root"),
           nb::arg("upper_body"), nb::arg("feet"), nb::arg("soles"), nb::arg("floor"),
           nb::arg("foot_contact_force"), nb::keep_alive<1, 2>(), nb::keep_alive<1, 3>(),
           nb::keep_alive<1, 4>())
      .def("update_damping", &fuzzypi::MujocoPlant::update_damping,
           nb::call_guard<nb::gil_scoped_release>())
      .def("set_push",
           [](fuzzypi::MujocoPlant& self, long first, long last, In force) {
             need(force, 3, "force");
             self.set_push(first, last, force.data());
           })
      // physics_steps(cmd, first, last, q, qd, tau): steps first..last-1; q, qd, tau filled
      .def("physics_steps",
           [](fuzzypi::MujocoPlant& self, In cmd, long first, long last, Mut q, Mut qd,
              Mut tau) {
             const size_t n = size_t(self.n());
             need(cmd, size_t(self.n_arm()), "cmd");
             shaped(q, n, "q");
             shaped(qd, n, "qd");
             shaped(tau, n, "tau");
             nb::gil_scoped_release released;  // as the mujoco package's own mj_step
             self.physics_steps(cmd.data(), first, last, q.data(), qd.data(), tau.data());
           })
      .def("settle",
           [](fuzzypi::MujocoPlant& self, long steps, int period, Mut q, Mut qd, Mut tau) {
             const size_t n = size_t(self.n());
             if (period < 1) throw std::invalid_argument("period: at least 1 physics step");
             shaped(q, n, "q");
             shaped(qd, n, "qd");
             shaped(tau, n, "tau");
             nb::gil_scoped_release released;
             self.settle(steps, period, q.data(), qd.data(), tau.data());
           })
      // (v as 3 floats, w, origin, quaternion xyzw, rotation 3x3, momentum, end effector,
      //  centre of pressure, foot forces, support polygon (K, 2)) after mj_forward
      .def("forward_read_out", [](fuzzypi::MujocoPlant& self) {
        fuzzypi::MujocoReadOut o;
        {
          nb::gil_scoped_release released;
          self.forward_read_out(o);
        }
        return nb::make_tuple(floats(o.v, 3), array(o.w, 3), array(o.origin, 3),
                              array(o.quat, 4), array(o.r, 3, 3), array(o.momentum, 3),
                              array(o.ee, 3), array(o.cop, 3),
                              array(o.forces.data(), o.forces.size()),
                              array(o.polygon.data(), o.polygon.size() / 2, 2));
      });

  m.def("momentum_about", [](In point, In mass, In inertia, In com, In rot, In v, In w) {
    const size_t n = mass.size();
    need(point, 3, "point");
    need(inertia, 3 * n, "inertia");
    need(com, 3 * n, "com");
    need(rot, 9 * n, "rot");
    need(v, 3 * n, "v");
    need(w, 3 * n, "w");
    double out[3];
    fuzzypi::momentum_about(int(n), point.data(), mass.data(), inertia.data(), com.data(),
                            rot.data(), v.data(), w.data(), out);
    return array(out, 3);
  }, nb::arg("point"), nb::arg("mass"), nb::arg("inertia"), nb::arg("com"), nb::arg("rot"),
     nb::arg("v"), nb::arg("w"));

  // PyBullet's answers as columns (fuzzypi_sim.world: the tuples' fields, the same doubles).
  m.def("joint_state_columns", [](nb::handle states, Mut q, Mut qd) {
    const Py_ssize_t n = Py_ssize_t(q.size());
    shaped(qd, size_t(n), "qd");
    columns(states.ptr(), n, 0, 0, q.data(), "joint states");
    columns(states.ptr(), n, 1, 0, qd.data(), "joint states");
  }, nb::arg("states"), nb::arg("q"), nb::arg("qd"));
  m.def("link_state_columns", [](nb::handle links, Mut com, Mut rot, Mut v, Mut w) {
    const size_t n = com.size() / 3;
    shaped(com, 3 * n, "com");
    shaped(rot, 9 * n, "rot");
    shaped(v, 3 * n, "v");
    shaped(w, 3 * n, "w");
    PyObject* seq = links.ptr();
    columns(seq, Py_ssize_t(n), 0, 3, com.data(), "link states");
    columns(seq, Py_ssize_t(n), 6, 3, v.data(), "link states (computeLinkVelocity=1)");
    columns(seq, Py_ssize_t(n), 7, 3, w.data(), "link states (computeLinkVelocity=1)");
    double quat[4];
    for (size_t i = 0; i < n; ++i) {
      PyObject* q = fast(PySequence_Fast_GET_ITEM(fast(PySequence_Fast_GET_ITEM(seq, Py_ssize_t(i)),
                                                        2, "link states"),
                                                   1),
                         4, "link states");
      for (int d = 0; d < 4; ++d) quat[d] = number(q, d);
      fuzzypi::rotation_from_quaternion(quat, rot.data() + 9 * i);
    }
  }, nb::arg("links"), nb::arg("com"), nb::arg("rot"), nb::arg("v"), nb::arg("w"));
  m.def("square_block", [](nb::handle rows, Py_ssize_t start, Mut out) {
    const Py_ssize_t n = Py_ssize_t(std::lround(std::sqrt(double(out.size()))));
    shaped(out, size_t(n * n), "out");
    PyObject* seq = fast(rows.ptr(), start + n, "rows");
    for (Py_ssize_t i = 0; i < n; ++i) {
      PyObject* row = fast(PySequence_Fast_GET_ITEM(seq, start + i), start + n, "rows");
      for (Py_ssize_t j = 0; j < n; ++j) out.data()[i * n + j] = number(row, start + j);
    }
  }, nb::arg("rows"), nb::arg("start"), nb::arg("out"));
  m.def("rotation_from_quaternion", [](In q) {
    need(q, 4, "quaternion");
    double r[9];
    fuzzypi::rotation_from_quaternion(q.data(), r);
    return array(r, 9);
  }, nb::arg("quaternion"));

  m.def("convex_hull", [](In points) {
    if (points.size() % 2) throw std::invalid_argument("convex_hull: (x, y) pairs");
    const std::vector<double> hull = fuzzypi::convex_hull(points.data(), int(points.size() / 2));
    return array(hull.data(), hull.size() / 2, 2);
  }, nb::arg("points"));
}
