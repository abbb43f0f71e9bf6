// See plant_core.hpp. The operations are those of the Python references in the same order where
// that order is defined; the summations of a matrix product go by ascending index.
#include "plant_core.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace fuzzypi {

ServoCore::ServoCore(ServoTables t) : t_(std::move(t)) {
  const size_t n = t_.kp.size();
  if (t_.q0.size() != n || t_.damping.size() != n || t_.effort_limit.size() != n)
    throw std::invalid_argument("ServoCore: kp, q0, damping and effort_limit need one value per joint");
  if (t_.ki.size() != t_.arm.size() || t_.integral_limit.size() != t_.arm.size())
    throw std::invalid_argument("ServoCore: ki and integral_limit need one value per arm joint");
  is_arm_.assign(n, -1);
  for (size_t a = 0; a < t_.arm.size(); ++a) {
    const int j = t_.arm[a];
    if (j < 0 || size_t(j) >= n) throw std::invalid_argument("ServoCore: arm index out of range");
    is_arm_[j] = int(a);
  }
  for (int j : t_.implicit)
    if (j < 0 || size_t(j) >= n) throw std::invalid_argument("ServoCore: implicit index out of range");
  d_eff_.assign(n * n, 0.0);
  for (size_t i = 0; i < n; ++i) d_eff_[i * n + i] = t_.damping[i];
  integral_.assign(t_.arm.size(), 0.0);
  error_.assign(n, 0.0);
  const size_t u = t_.implicit.size();
  a_.assign(u * u, 0.0);
  x_.assign(u * u, 0.0);
}

bool ServoCore::set_mass_block(const double* m_u) {
  // Solve (M_u + dt D) X = M_u by Gaussian elimination with partial pivoting (as LAPACK's
  // dgesv pivots), then D_eff's block is D X, D the implicit joints' damping gains.
  const int u = n_implicit(), n = this->n();
  std::vector<double>& a = a_;
  std::vector<double>& x = x_;
  for (int i = 0; i < u; ++i)
    for (int j = 0; j < u; ++j) {
      a[i * u + j] = m_u[i * u + j];
      x[i * u + j] = m_u[i * u + j];
    }
  for (int i = 0; i < u; ++i) a[i * u + i] += t_.dt * t_.damping[t_.implicit[i]];
  for (int k = 0; k < u; ++k) {
    int p = k;
    for (int i = k + 1; i < u; ++i)
      if (std::fabs(a[i * u + k]) > std::fabs(a[p * u + k])) p = i;
    if (!(a[p * u + k] != 0.0) || !std::isfinite(a[p * u + k])) return false;
    if (p != k)
      for (int j = 0; j < u; ++j) {
        std::swap(a[k * u + j], a[p * u + j]);
        std::swap(x[k * u + j], x[p * u + j]);
      }
    for (int i = k + 1; i < u; ++i) {
      const double f = a[i * u + k] / a[k * u + k];
      if (f == 0.0) continue;
      for (int j = k + 1; j < u; ++j) a[i * u + j] -= f * a[k * u + j];
      for (int j = 0; j < u; ++j) x[i * u + j] -= f * x[k * u + j];
    }
  }
  for (int k = u - 1; k >= 0; --k)
    for (int j = 0; j < u; ++j) {
      double s = x[k * u + j];
      for (int l = k + 1; l < u; ++l) s -= a[k * u + l] * x[l * u + j];
      x[k * u + j] = s / a[k * u + k];
    }
  for (int i = 0; i < u; ++i) {
    const double d = t_.damping[t_.implicit[i]];
    for (int j = 0; j < u; ++j) d_eff_[t_.implicit[i] * n + t_.implicit[j]] = d * x[i * u + j];
  }
  return true;
}

void ServoCore::torque(const double* q, const double* qd, const double* cmd, double* tau) {
  const int n = this->n();
  for (int j = 0; j < n; ++j) {
    const int a = is_arm_[j];
    error_[j] = (a >= 0 ? cmd[a] : 0.0) - qd[j];
  }
  for (int i = 0; i < n; ++i) {
    const double* row = &d_eff_[size_t(i) * n];
    double s = 0.0;
    for (int j = 0; j < n; ++j) s += row[j] * error_[j];
    tau[i] = t_.kp[i] * (t_.q0[i] - q[i]) + s;
  }
  for (int a = 0; a < n_arm(); ++a) {
    const int j = t_.arm[a];
    const double lim = t_.integral_limit[a];
    double v = integral_[a] + error_[j] * t_.dt;
    v = std::min(std::max(v, -lim), lim);
    integral_[a] = v;
    tau[j] += t_.ki[a] * v;
  }
  for (int i = 0; i < n; ++i) {
    const double e = t_.effort_limit[i];
    tau[i] = std::min(std::max(tau[i], -e), e);
  }
}

void momentum_about(int n, const double* point, const double* mass, const double* inertia,
                    const double* com, const double* rot, const double* v, const double* w,
                    double out[3]) {
  double sx = 0.0, sy = 0.0, sz = 0.0;
  for (int b = 0; b < n; ++b) {
    const double* r = rot + 9 * b;
    const double* wb = w + 3 * b;
    double body[3];  // R I R^T w: w in the inertial frame, scaled, back to world axes
    for (int j = 0; j < 3; ++j)
      body[j] = inertia[3 * b + j] * (r[j] * wb[0] + r[3 + j] * wb[1] + r[6 + j] * wb[2]);
    double spin[3];
    for (int i = 0; i < 3; ++i)
      spin[i] = r[3 * i] * body[0] + r[3 * i + 1] * body[1] + r[3 * i + 2] * body[2];
    const double dx = com[3 * b] - point[0], dy = com[3 * b + 1] - point[1],
                 dz = com[3 * b + 2] - point[2];
    const double px = mass[b] * v[3 * b], py = mass[b] * v[3 * b + 1], pz = mass[b] * v[3 * b + 2];
    sx += spin[0] + (dy * pz - dz * py);
    sy += spin[1] + (dz * px - dx * pz);
    sz += spin[2] + (dx * py - dy * px);
  }
  out[0] = sx;
  out[1] = sy;
  out[2] = sz;
}

void rotation_from_quaternion(const double q[4], double r[9]) {
  const double x = q[0], y = q[1], z = q[2], w = q[3];
  const double d = x * x + y * y + z * z + w * w, s = 2.0 / d;
  const double xs = x * s, ys = y * s, zs = z * s;
  const double wx = w * xs, wy = w * ys, wz = w * zs;
  const double xx = x * xs, xy = x * ys, xz = x * zs;
  const double yy = y * ys, yz = y * zs, zz = z * zs;
  r[0] = 1.0 - (yy + zz);
  r[1] = xy - wz;
  r[2] = xz + wy;
  r[3] = xy + wz;
  r[4] = 1.0 - (xx + zz);
  r[5] = yz - wx;
  r[6] = xz - wy;
  r[7] = yz + wx;
  r[8] = 1.0 - (xx + yy);
}

namespace {

using Point = std::pair<double, double>;

// One chain of the monotone chain: drop the last kept point while the turn is not to the left.
std::vector<Point> half_hull(const std::vector<Point>& pts) {
  std::vector<Point> out;
  for (const Point& p : pts) {
    while (out.size() >= 2) {
      const Point& a = out[out.size() - 2];
      const Point& b = out[out.size() - 1];
      if (!((b.first - a.first) * (p.second - a.second) -
                (b.second - a.second) * (p.first - a.first) <=
            0))
        break;
      out.pop_back();
    }
    out.push_back(p);
  }
  return out;
}

}  // namespace

std::vector<double> convex_hull(const double* xy, int n) {
  std::vector<Point> pts;
  pts.reserve(n);
  for (int i = 0; i < n; ++i) pts.emplace_back(xy[2 * i], xy[2 * i + 1]);
  std::sort(pts.begin(), pts.end());
  pts.erase(std::unique(pts.begin(), pts.end()), pts.end());
  std::vector<double> out;
  if (pts.size() <= 2) {
    for (const Point& p : pts) {
      out.push_back(p.first);
      out.push_back(p.second);
    }
    return out;
  }
  std::vector<Point> lower = half_hull(pts);
  std::reverse(pts.begin(), pts.end());
  std::vector<Point> upper = half_hull(pts);
  for (size_t i = 0; i + 1 < lower.size(); ++i) {
    out.push_back(lower[i].first);
    out.push_back(lower[i].second);
  }
  for (size_t i = 0; i + 1 < upper.size(); ++i) {
    out.push_back(upper[i].first);
    out.push_back(upper[i].second);
  }
  return out;
}

}  // namespace fuzzypi
