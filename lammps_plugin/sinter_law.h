/* -*- c++ -*- ------------------------------------------------------------
   sinternet: the Coble-growth sintering contact law, Eq. (1a-c) of
   C. Wang & S. Chen, "Application of the complex network method in
   solid-state sintering".

   One place for the law.  The pair style's compute() and single() and the
   overdamped integrator all call these inline functions, so the explicit and
   the inertia-free paths cannot drift apart.

   Conventions (SI units):
     n      = (x_i - x_j) / r, unit normal pointing from j to i
     h      = R_i + R_j - r            overlap, > 0 in contact
     R_p    = 2 R_i R_j / (R_i + R_j)  (= R for equal particles)
     a      = sqrt(2 h R_p)            Coble neck radius
     hdot   = -(v_i - v_j) . n
     N_s    = c_n hdot - F_s,  c_n = pi a^4 / (8 Delta_b),  F_s = 9/8 pi R_p gamma
              N_s > 0 pushes the pair apart (repulsive), < 0 pulls it together
     T_s    = -c_t u_dot,       c_t = eta pi a^2 R_p^2 / (8 Delta_b)
              u_dot = tangential relative velocity of the two particles at the
              neck, rotations included.  The lever arms are the distances of
              the centres to the neck plane (the plane of the circle where the
              two spheres intersect): l_i = (r^2 + R_i^2 - R_j^2) / (2 r),
              l_j = r - l_i.  Since l_i + l_j = r the tangential force and its
              torques conserve angular momentum exactly (lever arms R_i, R_j
              would not, by h n x T_s per contact).
     Delta_b = Omega dDb0 exp(-Q_b / (R T)) / (k T)

   This file is part of sinternet, distributed under the GNU General Public
   License version 2 or later (see LICENSE).
------------------------------------------------------------------------- */

#ifndef SINTERNET_SINTER_LAW_H
#define SINTERNET_SINTER_LAW_H

#include <algorithm>
#include <cmath>
#include <cstring>

namespace SinterLaw {

constexpr double PI = 3.14159265358979323846;
constexpr double BOLTZMANN = 1.380649e-23;      // J/K
constexpr double GAS_CONSTANT = 8.314462618;    // J/(mol K)

/* The six material parameters of one type pair, as given to pair_coeff. */
struct Material {
  double temperature;    // K
  double dDb0;           // m^3/s, delta_b D_0b
  double Qb;             // J/mol
  double gamma;          // J/m^2
  double omega;          // m^3
  double eta;            // dimensionless
};

/* Coefficients derived once per type pair (init_one), used per contact. */
struct Coeffs {
  double delta_b;    // m^6/(J s)
  double kn;         // pi / (8 Delta_b): c_n = kn a^4
  double kt;         // eta pi / (8 Delta_b): c_t = kt a^2 R_p^2
  double ks;         // 9/8 pi gamma: F_s = ks R_p
};

inline double delta_b(const Material &m)
{
  const double T = m.temperature;
  return m.omega * m.dDb0 * std::exp(-m.Qb / (GAS_CONSTANT * T)) / (BOLTZMANN * T);
}

inline Coeffs derive(const Material &m)
{
  Coeffs c;
  c.delta_b = delta_b(m);
  c.kn = PI / (8.0 * c.delta_b);
  c.kt = m.eta * PI / (8.0 * c.delta_b);
  c.ks = 9.0 / 8.0 * PI * m.gamma;
  return c;
}

/* Geometry and viscous coefficients of one contact. */
struct Contact {
  double r;         // centre distance
  double n[3];      // unit normal, j -> i
  double h;         // overlap
  double Rp;        // reduced radius
  double a;         // neck radius (Coble), sqrt(2 h R_p)
  double cn;        // normal viscous coefficient, N s/m
  double ct;        // tangential viscous coefficient, N s/m
  double Fs;        // magnitude of the attractive sintering force, N
  double li, lj;    // lever arms: distances of the centres to the neck plane
};

/* Fill the contact from the centre offset del = x_i - x_j (r > 0, h > 0 assumed).
   amin is the minimum neck radius, in units of R_p, used in the viscous
   coefficients only (0 = the exact law); it regularises new contacts, whose
   Coble neck a -> 0 would offer no viscous resistance at all. */
inline void contact(const Coeffs &k, const double del[3], double r, double ri, double rj,
                    double amin, Contact &c)
{
  c.r = r;
  const double rinv = 1.0 / r;
  c.n[0] = del[0] * rinv;
  c.n[1] = del[1] * rinv;
  c.n[2] = del[2] * rinv;
  c.h = ri + rj - r;
  c.Rp = 2.0 * ri * rj / (ri + rj);
  // (h > 0 for a contact; a pair at or past touching gets a = 0, never a negative a^2, so
  // that c_n, c_t >= 0 and the viscous matrix stays positive semi-definite for any geometry)
  double a2 = std::max(2.0 * c.h * c.Rp, 0.0);
  c.a = std::sqrt(a2);
  const double amin2 = amin * amin * c.Rp * c.Rp;
  if (a2 < amin2) a2 = amin2;
  c.cn = k.kn * a2 * a2;
  c.ct = k.kt * a2 * c.Rp * c.Rp;
  c.Fs = k.ks * c.Rp;
  c.li = 0.5 * (r + (ri - rj) * (ri + rj) * rinv);
  c.lj = r - c.li;
}

/* Relative velocity of the two particles at the neck, split into the normal
   rate hdot = -(v_i - v_j).n and the tangential vector u_dot.
   The neck centre sits at -l_i n from centre i and at +l_j n from centre j. */
inline void relative_velocity(const Contact &c, const double vi[3], const double vj[3],
                              const double wi[3], const double wj[3], double &hdot, double udot[3])
{
  const double li = c.li, lj = c.lj;
  const double *n = c.n;
  const double vr[3] = {vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]};
  const double vn = vr[0] * n[0] + vr[1] * n[1] + vr[2] * n[2];
  hdot = -vn;
  // (l_i w_i + l_j w_j) x n
  const double s[3] = {li * wi[0] + lj * wj[0], li * wi[1] + lj * wj[1], li * wi[2] + lj * wj[2]};
  const double sxn[3] = {s[1] * n[2] - s[2] * n[1], s[2] * n[0] - s[0] * n[2],
                         s[0] * n[1] - s[1] * n[0]};
  udot[0] = vr[0] - vn * n[0] - sxn[0];
  udot[1] = vr[1] - vn * n[1] - sxn[1];
  udot[2] = vr[2] - vn * n[2] - sxn[2];
}

/* The closing rate hdot = -(v_i - v_j).n of a pair (a contact or a gap) along its normal n,
   j -> i: the normal part of relative_velocity without the tangential one. */
inline double closing_rate(const double vi[3], const double vj[3], const double n[3])
{
  return -((vi[0] - vj[0]) * n[0] + (vi[1] - vj[1]) * n[1] + (vi[2] - vj[2]) * n[2]);
}

/* Forces of Eq. (1a,b) on particle i (j receives the opposite force) and the
   torques on i and j.  Returns N_s (signed, > 0 repulsive). */
inline double forces(const Contact &c, double hdot, const double udot[3], double fi[3],
                     double ti[3], double tj[3], double Ts[3])
{
  const double li = c.li, lj = c.lj;
  const double Ns = c.cn * hdot - c.Fs;
  const double *n = c.n;
  Ts[0] = -c.ct * udot[0];
  Ts[1] = -c.ct * udot[1];
  Ts[2] = -c.ct * udot[2];
  fi[0] = Ns * n[0] + Ts[0];
  fi[1] = Ns * n[1] + Ts[1];
  fi[2] = Ns * n[2] + Ts[2];
  // torque on i: (-l_i n) x T_s ; on j: (l_j n) x (-T_s)
  const double nxT[3] = {n[1] * Ts[2] - n[2] * Ts[1], n[2] * Ts[0] - n[0] * Ts[2],
                         n[0] * Ts[1] - n[1] * Ts[0]};
  ti[0] = -li * nxT[0];
  ti[1] = -li * nxT[1];
  ti[2] = -li * nxT[2];
  tj[0] = -lj * nxT[0];
  tj[1] = -lj * nxT[1];
  tj[2] = -lj * nxT[2];
  return Ns;
}

/* The viscous part of Eq. (1a,b) for given (generalised) velocities: the
   forces() of those velocities without the sintering term, computed as such
   (not as a difference, which would cancel catastrophically for small
   velocities).  Force fi on i (j receives -fi), torques ti on i and tj on j.
   Minus these is the action of the symmetric positive semi-definite viscous
   matrix C of the contact: the operator of the inertia-free integrator.
   Returns the quadratic form V.C V = c_n hdot^2 + c_t |u_dot|^2 of the contact (the
   dissipation rate), a sum of squares: never negative. */
inline double viscous_forces(const Contact &c, const double vi[3], const double vj[3],
                             const double wi[3], const double wj[3], double fi[3], double ti[3],
                             double tj[3])
{
  Contact cv = c;
  cv.Fs = 0.0;
  double hdot, udot[3], Ts[3];
  relative_velocity(cv, vi, vj, wi, wj, hdot, udot);
  forces(cv, hdot, udot, fi, ti, tj, Ts);
  return c.cn * hdot * hdot + c.ct * (udot[0] * udot[0] + udot[1] * udot[1] + udot[2] * udot[2]);
}

/* Diagonal of the contact's viscous matrix C for the velocity components of
   particle i (dv_i: vx vy vz, dw_i: wx wy wz) and of particle j (lever arm
   l_j): the Jacobi preconditioner of the inertia-free integrator.
     C_vv = c_n n n^T + c_t (I - n n^T),   C_ww(i) = c_t l_i^2 (I - n n^T)   */
inline void viscous_diagonal(const Contact &c, double dv[3], double dwi[3], double dwj[3])
{
  for (int k = 0; k < 3; k++) {
    const double nn = c.n[k] * c.n[k];
    dv[k] = c.cn * nn + c.ct * (1.0 - nn);
    dwi[k] = c.ct * c.li * c.li * (1.0 - nn);
    dwj[k] = c.ct * c.lj * c.lj * (1.0 - nn);
  }
}

/* The same viscous action for discs in the plane (2d: velocity components v_x, v_y, omega_z
   per particle), in the compact form the inertia-free integrator streams over: each contact
   acts as c_n g_n g_n^T + c_t g_t g_t^T on (v_i, w_i, v_j, w_j) with g_n = (n, 0, -n, 0) and
   g_t = (t, -l_i, -t, -l_j), t = (-n_y, n_x).  The x, y parts are handled as pairs (v2d:
   GCC/Clang vector extensions, one SSE2/NEON register each).  (The same operations in the
   same order as the scalar form fn = c_n (dx n_x + dy n_y), ft = c_t (n_x dy - n_y dx -
   l_i w_i - l_j w_j), F = fn n + ft t, torques -l_i ft, -l_j ft.) */
typedef double v2d __attribute__((vector_size(16)));

struct PlaneContact {
  int oi, oj;    // offsets of the two particles in the vectors (3 entries per particle)
  int ojw;       // where j's share is added (oj, or a scratch slot when it is dropped)
  int half;      // 1 when j's share is dropped (the contact's other half is on j's rank)
  v2d n;         // unit normal (x, y)
  v2d c;         // (c_n, c_t)
  v2d l;         // lever arms (l_i, l_j)
};

inline PlaneContact plane_contact(const Contact &c, int oi, int oj, int ojw)
{
  PlaneContact q;
  q.oi = oi;
  q.oj = oj;
  q.ojw = ojw;
  q.half = ojw != oj ? 1 : 0;
  q.n = v2d{c.n[0], c.n[1]};
  q.c = v2d{c.cn, c.ct};
  q.l = v2d{c.li, c.lj};
  return q;
}

/* out += C_contact in, for one contact (in and out: 3 entries per particle); returns the
   contact's quadratic form in.C_contact in = c_n (g_n.in)^2 + c_t (g_t.in)^2 >= 0.  The
   contact is taken by value: the stores below cannot alias it. */
inline double plane_viscous_add(const PlaneContact q, const double *in, double *out)
{
  auto load2 = [](const double *a) {
    v2d r;
    std::memcpy(&r, a, sizeof r);
    return r;
  };
  auto store2 = [](double *a, v2d r) {
    std::memcpy(a, &r, sizeof r);
  };
  const double *vi = in + q.oi, *vj = in + q.oj;
  const v2d d = load2(vi) - load2(vj);    // (dx, dy)
  const v2d t = {-q.n[1], q.n[0]};
  const v2d dn2 = d * q.n, dt2 = d * t;
  const double gn = dn2[0] + dn2[1];
  const double gt = dt2[0] + dt2[1] - q.l[0] * vi[2] - q.l[1] * vj[2];
  const double fn = q.c[0] * gn;
  const double ft = q.c[1] * gt;
  const v2d F = fn * q.n + ft * t;
  const v2d tq = ft * q.l;    // (l_i ft, l_j ft)
  double *oi = out + q.oi, *oj = out + q.ojw;
  store2(oi, load2(oi) + F);
  oi[2] -= tq[0];
  store2(oj, load2(oj) - F);
  oj[2] -= tq[1];
  return fn * gn + ft * gt;
}

}    // namespace SinterLaw

#endif
