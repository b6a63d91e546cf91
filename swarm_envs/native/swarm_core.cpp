// The swarm core's hot loops (swarm_envs/native/core_kernels.py), bit for bit the numpy core's numbers.
//
// Built by swarm_envs/native with -ffp-contract=off (no fused multiply-add: every product and sum is rounded
// as numpy rounds it) and without -ffast-math; sin/cos are glibc's, the functions numpy's float64 sin/cos
// call. Each expression below is the numpy expression it replaces, in the same order of operations.
//   unicycle_step   swarm_envs.world.step_unicycle + UnicycleDynamics.step's mask (thesis App. A.1)
//   complete_pairs  the pair quantities of the complete graph (swarm_envs.neighbors.compute_neighborhood)
//   colias_forces   one physics sub-step's wheel forces of swarm_envs.physics.ColiasDynamics.step
//   proximity       the ring-segment IR readings of swarm_envs.sensors.proximity (with pair_geometry)
//   wall_columns    the wall features of SwarmTask._wall_columns (swarm_envs.world.Geometry.wall_features)
#include <cmath>
#include <cstdint>
#include <vector>

namespace {

// numpy's float64 remainder (npy_divmod): the result has the sign of b. fmod is exact, so for b > 0 and
// a in (-b, 2 b) it is a (|a| < b) or a - b (b <= a < 2 b: exact by Sterbenz's lemma); std::fmod otherwise.
inline double py_mod(double a, double b) {
  double m;
  if (b > 0.0 && a > -b && a < b)
    m = a;
  else if (b > 0.0 && a >= b && a < 2.0 * b)
    m = a - b;
  else
    m = std::fmod(a, b);
  if (m != 0.0) {
    if ((b < 0.0) != (m < 0.0)) m += b;
  } else {
    m = std::copysign(0.0, b);
  }
  return m;
}

// np.maximum / np.minimum on non-NaN inputs: the first argument on ties
inline double np_max(double a, double b) { return (a >= b || std::isnan(a)) ? a : b; }
inline double np_min(double a, double b) { return (a <= b || std::isnan(a)) ? a : b; }

inline double bound(double x, double L, int torus) {
  if (!torus) return np_min(np_max(x, 0.0), L);
  if (x < 0.0) x = x + L;
  if (x >= L) x = x - L;
  return x;
}

}  // namespace

extern "C" {

// n agents (all env copies); state (5 n): pos (n, 2), theta (n), vel (n, 2), updated in place where
// move[i] != 0. action (n, 2) in [-1, 1] (the core clips); dbl: double integrator.
void unicycle_step(int64_t n, double* state, const double* action, const uint8_t* move, int dbl, double v_max,
                   double omega_max, double dt, int substeps, double damping, double size,
                   int torus) {
  double *pos = state, *theta = state + 2 * n, *vel = state + 3 * n;
  const double two_pi = 2.0 * M_PI;
  const double keep = 1.0 - damping;
  for (int64_t i = 0; i < n; ++i) {
    if (!move[i]) continue;
    const double cmd_v = action[2 * i] * v_max;
    const double cmd_w = action[2 * i + 1] * omega_max;
    double x = pos[2 * i], y = pos[2 * i + 1], th = theta[i];
    double v, w, acc_v = 0.0, acc_w = 0.0;
    if (dbl) {
      v = vel[2 * i], w = vel[2 * i + 1];
      acc_v = dt * cmd_v, acc_w = dt * cmd_w;
    } else {
      v = cmd_v, w = cmd_w;
    }
    for (int k = 0; k < substeps; ++k) {
      if (dbl) {
        v = np_min(np_max(v * keep + acc_v, -v_max), v_max);
        w = np_min(np_max(w * keep + acc_w, -omega_max), omega_max);
      }
      const double step = dt * v;
      const double tc = std::cos(th) * step, ts = std::sin(th) * step;
      x = bound(x + tc, size, torus);
      y = bound(y + ts, size, torus);
      th = py_mod(th + dt * w, two_pi);
    }
    pos[2 * i] = x, pos[2 * i + 1] = y, theta[i] = th;
    vel[2 * i] = v, vel[2 * i + 1] = w;
  }
}

// E copies of N agents, all active, the complete graph: per directed pair (e, i, j != i) in lexicographic
// order dx, dy (p_j - p_i, minimal image on the torus), dist, cos/sin of the bearing and, when rel != 0, of
// the relative orientation: Geometry.displacement, the dense path of compute_neighborhood and
// _direction_terms, expression by expression.
// out: (5 or 7, E N (N - 1)) rows dx, dy, dist, cos_b, sin_b[, cos_rel, sin_rel].
void complete_pairs(int64_t E, int64_t N, const double* pos, const double* theta, double size, int torus, int rel,
                    double* out) {
  const int64_t M = E * N * (N - 1);
  double *dx_out = out, *dy_out = out + M, *dist_out = out + 2 * M, *cb_out = out + 3 * M, *sb_out = out + 4 * M;
  double *cr_out = out + 5 * M, *sr_out = out + 6 * M;
  int64_t m = 0;
  std::vector<double> cs(2 * N);  // cos, sin of one copy's headings (np.cos(theta), np.sin(theta))
  for (int64_t e = 0; e < E; ++e) {
    const double* p = pos + 2 * e * N;
    const double* th = theta + e * N;
    for (int64_t j = 0; j < N; ++j) cs[2 * j] = std::cos(th[j]), cs[2 * j + 1] = std::sin(th[j]);
    for (int64_t i = 0; i < N; ++i) {
      const double ci = cs[2 * i], si = cs[2 * i + 1];
      for (int64_t j = 0; j < N; ++j) {
        if (j == i) continue;
        double dx = p[2 * j] - p[2 * i], dy = p[2 * j + 1] - p[2 * i + 1];
        if (torus) {
          dx = dx - size * std::nearbyint(dx / size);
          dy = dy - size * std::nearbyint(dy / size);
        }
        const double dist = std::sqrt(dx * dx + dy * dy);
        const double inv = 1.0 / np_max(dist, 1e-300);
        const double ux = dx * inv, uy = dy * inv;
        dx_out[m] = dx, dy_out[m] = dy, dist_out[m] = dist;
        cb_out[m] = ux * ci + uy * si;
        sb_out[m] = uy * ci - ux * si;
        if (rel) {
          const double cj = cs[2 * j], sj = cs[2 * j + 1];
          cr_out[m] = -(ux * cj + uy * sj);
          sr_out[m] = ux * sj - uy * cj;
        }
        ++m;
      }
    }
  }
}

// E copies of N robots: st (E, N, 6) = angle, x, y, vx, vy, omega; cmd_l, cmd_r (E, N) wheel commands;
// drive (E, N). Writes FORCE x, y and TORQUE of robot i of copy e to forces[(e * records + lo + i) * 3 + 0..2]
// (the robots' contiguous run of pymunk records), as ColiasDynamics.step's numpy expressions.
void colias_forces(int64_t E, int64_t N, const double* st, const double* cmd_l, const double* cmd_r,
                   const uint8_t* drive, double k, double m, double h, double grip, double radius, int64_t records,
                   int64_t lo, double* forces) {
  for (int64_t e = 0; e < E; ++e) {
    for (int64_t i = 0; i < N; ++i) {
      const int64_t a = e * N + i;
      const double* r = st + 6 * a;
      const double th = r[0], vx = r[3], vy = r[4], w = r[5];
      const double c = std::cos(th), s = std::sin(th);
      const double v = vx * c + vy * s;
      const double lateral = -vx * s + vy * c;
      const double wr = w * radius;
      const double f_l = k * (cmd_l[a] - (v - wr));
      const double f_r = k * (cmd_r[a] - (v + wr));
      const double f_lat = -np_min(np_max(m * lateral / h, -grip), grip);
      const bool d = drive[a] != 0;
      const double fwd = d ? f_l + f_r : 0.0;
      const double side = d ? f_lat : 0.0;
      double* f = forces + 3 * (e * records + lo + i);
      f[0] = fwd * c - side * s;
      f[1] = fwd * s + side * c;
      f[2] = d ? (f_r - f_l) * radius : 0.0;
    }
  }
}

// E copies of N robots, S sensors at bearings dirs (S): readings out (E, N, S) as sensors.proximity computes
// them from sensors.pair_geometry (hypot, atan2 and wrap_angle per pair, the nearest robot in the segment, the
// wall along the segment's axis).
void proximity(int64_t E, int64_t N, int64_t S, const double* pos, const double* theta, const uint8_t* alive,
               double size, const double* dirs, double half_width, double max_range, double body_radius,
               double* out) {
  const double inf = INFINITY, two_pi = 2.0 * M_PI, twice = 2.0 * body_radius;
  auto wrap = [&](double a) { return py_mod(a + M_PI, two_pi) - M_PI; };
  for (int64_t e = 0; e < E; ++e) {
    const double* p = pos + 2 * e * N;
    const double* th = theta + e * N;
    const uint8_t* al = alive + e * N;
    for (int64_t i = 0; i < N; ++i) {
      double* o = out + (e * N + i) * S;
      for (int64_t s = 0; s < S; ++s) o[s] = inf;  // robot gaps first
      for (int64_t j = 0; j < N; ++j) {
        if (j == i || !al[i] || !al[j]) continue;  // gap inf: never the minimum's only candidate
        const double dx = p[2 * j] - p[2 * i], dy = p[2 * j + 1] - p[2 * i + 1];
        const double gap = std::hypot(dx, dy) - twice;
        const double phi = wrap(std::atan2(dy, dx) - th[i]);
        for (int64_t s = 0; s < S; ++s)
          if (std::fabs(wrap(phi - dirs[s])) <= half_width) o[s] = np_min(o[s], gap);
      }
      const double x = p[2 * i], y = p[2 * i + 1];
      for (int64_t s = 0; s < S; ++s) {
        const double ang = th[i] + dirs[s];
        const double ux = std::cos(ang), uy = std::sin(ang);
        const double tx = ux > 0 ? (size - x) / ux : (ux < 0 ? -x / ux : inf);
        const double ty = uy > 0 ? (size - y) / uy : (uy < 0 ? -y / uy : inf);
        const double wall_gap = np_min(tx, ty) - body_radius;
        const double g = np_max(np_min(o[s], wall_gap), 0.0);
        const double reading = np_min(np_max(1.0 - g / max_range, 0.0), 1.0);
        o[s] = al[i] ? reading : 0.0;
      }
    }
  }
}

// n agents: d_wall / (size / 2), cos and sin of the wall's CCW bearing (App. A.2; ties: the first wall of
// x=0, y=0, x=size, y=size), as Geometry.wall_features and wrap_angle compute them.
// out: (3, n) rows d, cos, sin.
void wall_columns(int64_t n, const double* pos, const double* theta, double size, double* out) {
  double *d_out = out, *c_out = out + n, *s_out = out + 2 * n;
  const double angles[4] = {M_PI, -0.5 * M_PI, 0.0, 0.5 * M_PI};
  const double half = 0.5 * size, two_pi = 2.0 * M_PI;
  for (int64_t i = 0; i < n; ++i) {
    const double x = pos[2 * i], y = pos[2 * i + 1];
    const double gaps[4] = {x, y, size - x, size - y};
    int k = 0;
    for (int j = 1; j < 4; ++j)
      if (gaps[j] < gaps[k]) k = j;
    const double phi = py_mod(angles[k] - theta[i] + M_PI, two_pi) - M_PI;
    d_out[i] = gaps[k] / half;
    c_out[i] = std::cos(phi);
    s_out[i] = std::sin(phi);
  }
}

}  // extern "C"
