// What the contact stages share (contact_point.h).
#include "contact_point.h"

#include <algorithm>
#include <cmath>

namespace mass_spring_sim {

using Eigen::Vector3d;

namespace {

double clamp01(double t) { return std::clamp(t, 0.0, 1.0); }

// Closest points of the segments p + s dp and q + t dq, s and t in [0, 1]: where the gradient of
// |p + s dp - q - t dq|^2 vanishes, a = dp.dp, e = dq.dq, b = dp.dq, c = dp.(p - q),
// f = dq.(p - q): a s - b t = -c and b s - e t = -f; clamped to the segments, t then s again.
void closest_segments(const Vector3d& p, const Vector3d& dp, const Vector3d& q, const Vector3d& dq,
                      double* s, double* t) {
  const Vector3d r = p - q;
  const double a = dp.squaredNorm(), e = dq.squaredNorm(), f = dq.dot(r);
  if (!(a > 0.0) && !(e > 0.0)) {
    *s = *t = 0.0;
    return;
  }
  if (!(a > 0.0)) {
    *s = 0.0;
    *t = clamp01(f / e);
    return;
  }
  const double c = dp.dot(r);
  if (!(e > 0.0)) {
    *t = 0.0;
    *s = clamp01(-c / a);
    return;
  }
  const double b = dp.dot(dq), denom = a * e - b * b;
  *s = denom > 0.0 ? clamp01((b * f - c * e) / denom) : 0.0;  // parallel: any s, take 0
  *t = (b * *s + f) / e;
  if (*t < 0.0) {
    *t = 0.0;
    *s = clamp01(-c / a);
  } else if (*t > 1.0) {
    *t = 1.0;
    *s = clamp01((b - c) / a);
  }
}

}  // namespace

// The regions of the triangle's plane in turn: corners, edges, the inside.
Vector3d closest_on_triangle(const Vector3d& p, const Vector3d& a, const Vector3d& b,
                             const Vector3d& c, std::array<double, 3>* w, bool* inside) {
  *inside = false;
  const Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0.0 && d2 <= 0.0) return *w = {1, 0, 0}, a;
  const Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0.0 && d4 <= d3) return *w = {0, 1, 0}, b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
    const double t = d1 / (d1 - d3);
    return *w = {1 - t, t, 0}, a + t * ab;
  }
  const Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0.0 && d5 <= d6) return *w = {0, 0, 1}, c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
    const double t = d2 / (d2 - d6);
    return *w = {1 - t, 0, t}, a + t * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0) {
    const double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return *w = {0, 1 - t, t}, b + t * (c - b);
  }
  const double inv = 1.0 / (va + vb + vc);
  const double v = vb * inv, u = vc * inv;
  *inside = true;
  return *w = {1 - v - u, v, u}, a + v * ab + u * ac;
}

// A node that crosses exactly through an edge or a corner counts as in the triangle.
bool barycentric(const Vector3d& p, const Vector3d& a, const Vector3d& b, const Vector3d& c,
                 std::array<double, 3>* w) {
  const Vector3d v0 = b - a, v1 = c - a, v2 = p - a;
  const double d00 = v0.dot(v0), d01 = v0.dot(v1), d11 = v1.dot(v1);
  const double d20 = v2.dot(v0), d21 = v2.dot(v1);
  const double det = d00 * d11 - d01 * d01;
  if (!(det > 0.0)) return false;
  const double v = (d11 * d20 - d01 * d21) / det, u = (d00 * d21 - d01 * d20) / det;
  *w = {1.0 - v - u, v, u};
  constexpr double kBorder = -1e-9;
  return (*w)[0] >= kBorder && (*w)[1] >= kBorder && (*w)[2] >= kBorder;
}

double closest_segment_triangle(const Vector3d& p0, const Vector3d& p1,
                                const std::array<Vector3d, 3>& tri, double* s,
                                std::array<double, 3>* w, bool* crossing) {
  *crossing = false;
  // Through the triangle: the ends on either side of its plane, and where the segment meets the
  // plane inside it (weights clamped to the triangle).
  const Vector3d n = (tri[1] - tri[0]).cross(tri[2] - tri[0]);
  const double h0 = (p0 - tri[0]).dot(n), h1 = (p1 - tri[0]).dot(n);
  if ((h0 < 0.0 && h1 > 0.0) || (h0 > 0.0 && h1 < 0.0)) {
    const double t = h0 / (h0 - h1);
    if (barycentric(p0 + t * (p1 - p0), tri[0], tri[1], tri[2], w)) {
      for (double& wk : *w) wk = std::max(wk, 0.0);
      const double sum = (*w)[0] + (*w)[1] + (*w)[2];
      for (double& wk : *w) wk /= sum;
      *s = t;
      *crossing = true;
      return 0.0;
    }
  }
  // Otherwise the closest pair joins an end to the triangle or the segment to an edge.
  bool inside = false;
  double best = (closest_on_triangle(p0, tri[0], tri[1], tri[2], w, &inside) - p0).squaredNorm();
  *s = 0.0;
  std::array<double, 3> w1;
  const double d1 =
      (closest_on_triangle(p1, tri[0], tri[1], tri[2], &w1, &inside) - p1).squaredNorm();
  if (d1 < best) best = d1, *s = 1.0, *w = w1;
  for (int e = 0; e < 3; ++e) {
    const int f = (e + 1) % 3;
    double se = 0.0, te = 0.0;
    closest_segments(p0, p1 - p0, tri[e], tri[f] - tri[e], &se, &te);
    const double d = (p0 + se * (p1 - p0) - (tri[e] + te * (tri[f] - tri[e]))).squaredNorm();
    if (d < best) {
      best = d;
      *s = se;
      *w = {0.0, 0.0, 0.0};
      (*w)[e] = 1.0 - te;
      (*w)[f] = te;
    }
  }
  return best;
}

bool weigh_contact(const Model& model, const std::vector<std::uint8_t>& fixed, ContactStencil* c) {
  for (int k = 0; k < c->count; ++k) c->inv[k] = fixed[c->id[k]] ? 0.0 : model.inv_mass[c->id[k]];
  c->total = 0.0;
  for (int k = 0; k < c->count; ++k) c->total += c->b[k] * c->b[k] * c->inv[k];
  if (!(c->total > 0.0)) return false;
  for (int k = 0; k < c->count; ++k) c->inv[k] /= c->total;
  return true;
}

void push_contact(const ContactStencil& c, double depth, const Vector3d& normal, State* s) {
  for (int k = 0; k < c.count; ++k) {
    const Vector3d shift = depth * c.b[k] * c.inv[k] * normal;
    s->x.col(c.id[k]) += shift;
    s->x_prev.col(c.id[k]) += shift;
  }
}

Vector3d take_contact_approach(const ContactStencil& c, const Vector3d& normal, double mu_s,
                               double mu_k, State* s) {
  Vector3d r = Vector3d::Zero(), rv = Vector3d::Zero();
  for (int k = 0; k < c.count; ++k) {
    r += c.b[k] * (s->x.col(c.id[k]) - s->x_prev.col(c.id[k]));
    rv += c.b[k] * s->v.col(c.id[k]);
  }
  const double rvn = rv.dot(normal);
  if (rvn < 0.0)
    for (int k = 0; k < c.count; ++k) s->v.col(c.id[k]) -= rvn * c.b[k] * c.inv[k] * normal;
  const double rn = r.dot(normal);
  if (rn >= 0.0) return Vector3d::Zero();  // separating: no impulse
  for (int k = 0; k < c.count; ++k) s->x_prev.col(c.id[k]) += rn * c.b[k] * c.inv[k] * normal;
  // Node k's m (x - x_prev) changes by b[k] / total times the contact point's change, if it moves.
  double moved = 0.0;
  for (int k = 0; k < c.count; ++k) moved += c.inv[k] > 0.0 ? c.b[k] : 0.0;
  const double mass = moved / c.total;  // [kg]
  const Vector3d taken = -rn * mass * normal;
  if (mu_s <= 0.0) return taken;
  const Vector3d rt = r - rn * normal;
  const double slip = rt.norm();
  if (!(slip > 0.0)) return taken;
  const double fraction = std::min(1.0, (slip <= mu_s * -rn ? slip : mu_k * -rn) / slip);
  const Vector3d rvt = rv - rv.dot(normal) * normal;
  for (int k = 0; k < c.count; ++k) {
    s->x.col(c.id[k]) -= fraction * c.b[k] * c.inv[k] * rt;
    s->v.col(c.id[k]) -= fraction * c.b[k] * c.inv[k] * rvt;
  }
  return taken - fraction * mass * rt;
}

}  // namespace mass_spring_sim
