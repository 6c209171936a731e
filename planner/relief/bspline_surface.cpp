#include "planner/relief/bspline_surface.h"

#include <cmath>
#ifdef _OPENMP
#include <omp.h>
#endif

#include "core/errors.h"
#include "core/parallel.h"

namespace voxcam::relief {

int bsplineBasis(int n, double len, double t, double w[4], int d) {
  const double h = len / (n - 3);
  const double s = t / h;
  int k = int(std::floor(s));
  k = std::clamp(k, 0, n - 4);
  const double u = s - k;  // may leave [0, 1] just outside the domain: the end polynomial extends
  const double u2 = u * u, u3 = u2 * u, m = 1 - u;
  if (d == 0) {
    w[0] = m * m * m / 6;
    w[1] = (3 * u3 - 6 * u2 + 4) / 6;
    w[2] = (-3 * u3 + 3 * u2 + 3 * u + 1) / 6;
    w[3] = u3 / 6;
  } else if (d == 1) {
    w[0] = -m * m / 2 / h;
    w[1] = (3 * u2 - 4 * u) / 2 / h;
    w[2] = (-3 * u2 + 2 * u + 1) / 2 / h;
    w[3] = u2 / 2 / h;
  } else {
    const double h2 = h * h;
    w[0] = m / h2;
    w[1] = (3 * u - 2) / h2;
    w[2] = (1 - 3 * u) / h2;
    w[3] = u / h2;
  }
  return k;
}

namespace {

// A symmetric positive definite band matrix of half-bandwidth 3 (a cubic B-spline's normal
// matrix), factored as L·D·Lᵀ and solved for many right-hand sides at once, vectorized across
// them (Eigen's SimplicialLDLT solves one right-hand side at a time).
class Band3 {
 public:
  explicit Band3(int n) : n_(n), a_(size_t(n) * 4, 0.0) {}
  double& at(int i, int d) { return a_[size_t(i) * 4 + size_t(d)]; }  // A(i, i − d)
  double at(int i, int d) const { return a_[size_t(i) * 4 + size_t(d)]; }
  void factor() {
    for (int i = 0; i < n_; ++i) {
      for (int d = 3; d >= 1; --d) {
        const int j = i - d;
        if (j < 0) continue;
        double v = at(i, d);
        for (int e = d + 1; e <= 3; ++e) {  // k = i − e < j
          const int k = i - e;
          if (k < 0) continue;
          v -= at(i, e) * at(j, e - d) * at(k, 0);
        }
        at(i, d) = v / at(j, 0);  // L(i, j)
      }
      double dv = at(i, 0);
      for (int e = 1; e <= 3; ++e)
        if (i - e >= 0) dv -= at(i, e) * at(i, e) * at(i - e, 0);
      if (!(dv > 0)) throw InternalError("B-spline normal equations are not positive definite");
      at(i, 0) = dv;  // D(i)
    }
  }
  // One right-hand side of n contiguous values, overwritten with A⁻¹v.
  void solveOne(double* v) const {
    for (int i = 1; i < n_; ++i)
      for (int e = 1; e <= 3 && i - e >= 0; ++e) v[i] -= at(i, e) * v[i - e];
    for (int i = 0; i < n_; ++i) v[i] /= at(i, 0);
    for (int i = n_ - 2; i >= 0; --i)
      for (int e = 1; e <= 3 && i + e < n_; ++e) v[i] -= at(i + e, e) * v[i + e];
  }
  // x: n rows of m values (row i = unknown i), overwritten with A⁻¹x. Column chunks in parallel:
  // each column's arithmetic is the same as in one sweep over all of them.
  void solve(std::vector<double>& x, size_t m) {
    constexpr size_t kChunk = 256;
    const int64_t chunks = int64_t((m + kChunk - 1) / kChunk);
#pragma omp parallel for schedule(static)
    for (int64_t ch = 0; ch < chunks; ++ch) {
      const size_t c0 = size_t(ch) * kChunk, c1 = std::min(m, c0 + kChunk);
      for (int i = 0; i < n_; ++i) {
        double* xi = &x[size_t(i) * m];
        for (int e = 1; e <= 3 && i - e >= 0; ++e) {
          const double l = at(i, e);
          const double* xj = &x[size_t(i - e) * m];
          for (size_t c = c0; c < c1; ++c) xi[c] -= l * xj[c];
        }
      }
      for (int i = 0; i < n_; ++i) {
        const double inv = 1 / at(i, 0);
        double* xi = &x[size_t(i) * m];
        for (size_t c = c0; c < c1; ++c) xi[c] *= inv;
      }
      for (int i = n_ - 1; i >= 0; --i) {
        double* xi = &x[size_t(i) * m];
        for (int e = 1; e <= 3 && i + e < n_; ++e) {
          const double l = at(i + e, e);
          const double* xj = &x[size_t(i + e) * m];
          for (size_t c = c0; c < c1; ++c) xi[c] -= l * xj[c];
        }
      }
    }
  }

 private:
  int n_;
  std::vector<double> a_;
};

// Basis spans and weights at the samples ts, and the penalised normal matrix BᵀB + λ·s·DᵀD.
Band3 normalMatrix(int n, double len, const std::vector<double>& ts, double lambda,
                   std::vector<int>& k, std::vector<double>& w) {
  k.resize(ts.size());
  w.resize(ts.size() * 4);
  Band3 A(n);
  for (size_t i = 0; i < ts.size(); ++i) {
    k[i] = bsplineBasis(n, len, ts[i], &w[4 * i]);
    for (int q = 0; q < 4; ++q)
      for (int q2 = 0; q2 <= q; ++q2)
        A.at(k[i] + q, q - q2) += w[4 * i + size_t(q)] * w[4 * i + size_t(q2)];
  }
  // Scale λ by the data per control point so it means the same for any grid size.
  const double l = lambda * double(ts.size()) / n;
  const double c[3] = {1, -2, 1};
  for (int i = 0; i + 2 < n; ++i)
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b <= a; ++b) A.at(i + a, a - b) += l * c[a] * c[b];
  A.factor();
  return A;
}

}  // namespace

BSplineSurface BSplineSurface::fit(const ReliefGrid& g, int nu, int nv, double lambda) {
  if ((nu > 0 && nu < 4) || (nv > 0 && nv < 4))
    throw UsageError("the control grid needs at least 4 × 4 points", "--surface-grid");
  BSplineSurface s;
  s.nu_ = nu > 0 ? nu : std::max(4, g.cols);
  s.nv_ = nv > 0 ? nv : std::max(4, g.rows);
  s.w_ = g.width;
  s.h_ = g.height;
  std::vector<double> xs(size_t(g.cols)), ys(size_t(g.rows));
  for (int c = 0; c < g.cols; ++c) xs[size_t(c)] = g.xOf(c);
  for (int r = 0; r < g.rows; ++r) ys[size_t(r)] = g.yOf(r);
  std::vector<int> ku, kv;
  std::vector<double> wu, wv;
  Band3 Au = normalMatrix(s.nu_, s.w_, xs, lambda, ku, wu);
  Band3 Av = normalMatrix(s.nv_, s.h_, ys, lambda, kv, wv);
  const size_t rows = size_t(g.rows), cols = size_t(g.cols), nuS = size_t(s.nu_),
               nvS = size_t(s.nv_);
  // Y = Bvᵀ (Z Bu Au⁻¹): per image row r the u-fit c1 = Au⁻¹ Buᵀ z(r, ·), scattered into the four
  // control rows kv[r]..kv[r]+3 of Y. Each thread owns a band of Y's rows and fits the image rows
  // that touch it (a few at the band edges twice), so nothing races and there is no rows × nu
  // temporary (fresh large buffers cost page faults that dominate here).
  std::vector<double> Y(nvS * nuS, 0.0);
#pragma omp parallel
  {
#ifdef _OPENMP
    const int tid = omp_get_thread_num(), nt = omp_get_num_threads();
#else
    const int tid = 0, nt = 1;
#endif
    const int l0 = int(nvS * size_t(tid) / size_t(nt)),
              l1 = int(nvS * size_t(tid + 1) / size_t(nt));
    std::vector<double> t(nuS);
    for (size_t r = 0; r < rows; ++r) {
      if (kv[r] + 3 < l0 || kv[r] >= l1) continue;
      std::fill(t.begin(), t.end(), 0.0);
      const float* z = &g.z[cols * r];
      for (size_t c = 0; c < cols; ++c) {
        const double* w = &wu[4 * c];
        double* tk = &t[size_t(ku[c])];
        const double zc = z[c];
        tk[0] += w[0] * zc;
        tk[1] += w[1] * zc;
        tk[2] += w[2] * zc;
        tk[3] += w[3] * zc;
      }
      Au.solveOne(t.data());
      for (int q = 0; q < 4; ++q) {
        const int l = kv[r] + q;
        if (l < l0 || l >= l1) continue;
        const double w = wv[4 * r + size_t(q)];
        double* y = &Y[size_t(l) * nuS];
        for (size_t k = 0; k < nuS; ++k) y[k] += w * t[k];
      }
    }
  }
  Av.solve(Y, nuS);
  s.c_ = std::move(Y);  // nv rows of nu, u fastest
  return s;
}

double BSplineSurface::z(double x, double y) const {
  double wu[4], wv[4];
  const int i = bsplineBasis(nu_, w_, x, wu), j = bsplineBasis(nv_, h_, y, wv);
  double s = 0;
  for (int b = 0; b < 4; ++b)
    for (int a = 0; a < 4; ++a) s += wu[a] * wv[b] * control(i + a, j + b);
  return s;
}

BSplineSurface::Derivatives BSplineSurface::derivatives(double x, double y) const {
  double u0[4], u1[4], u2[4], v0[4], v1[4], v2[4];
  const int i = bsplineBasis(nu_, w_, x, u0, 0), j = bsplineBasis(nv_, h_, y, v0, 0);
  bsplineBasis(nu_, w_, x, u1, 1);
  bsplineBasis(nu_, w_, x, u2, 2);
  bsplineBasis(nv_, h_, y, v1, 1);
  bsplineBasis(nv_, h_, y, v2, 2);
  double f = 0, fu = 0, fv = 0, fuu = 0, fuv = 0, fvv = 0;
  for (int b = 0; b < 4; ++b)
    for (int a = 0; a < 4; ++a) {
      const double c = control(i + a, j + b);
      f += u0[a] * v0[b] * c;
      fu += u1[a] * v0[b] * c;
      fv += u0[a] * v1[b] * c;
      fuu += u2[a] * v0[b] * c;
      fuv += u1[a] * v1[b] * c;
      fvv += u0[a] * v2[b] * c;
    }
  Derivatives d;
  d.S = Vec3d(x, y, f);
  d.Su = Vec3d(1, 0, fu);
  d.Sv = Vec3d(0, 1, fv);
  d.Suu = Vec3d(0, 0, fuu);
  d.Suv = Vec3d(0, 0, fuv);
  d.Svv = Vec3d(0, 0, fvv);
  return d;
}

double BSplineSurface::normalCurvature(double x, double y, double du, double dv) const {
  const Derivatives d = derivatives(x, y);
  const Vec3d n = d.normal();
  const double L = d.Suu.dot(n), M = d.Suv.dot(n), N = d.Svv.dot(n);
  const double E = d.Su.dot(d.Su), F = d.Su.dot(d.Sv), G = d.Sv.dot(d.Sv);
  const double den = E * du * du + 2 * F * du * dv + G * dv * dv;
  if (!(den > 0)) return 0;
  return (L * du * du + 2 * M * du * dv + N * dv * dv) / den;
}

std::vector<float> BSplineSurface::sample(const std::vector<double>& xs,
                                          const std::vector<double>& ys) const {
  const size_t nx = xs.size(), ny = ys.size();
  std::vector<int> ku(nx), kv(ny);
  std::vector<double> wu(nx * 4), wv(ny * 4);
  for (size_t i = 0; i < nx; ++i) ku[i] = bsplineBasis(nu_, w_, xs[i], &wu[4 * i]);
  for (size_t j = 0; j < ny; ++j) kv[j] = bsplineBasis(nv_, h_, ys[j], &wv[4 * j]);
  // Per output row j: the v-direction combination of four control rows (nu values, a small
  // per-thread buffer), then four u-weights per sample. No nv × nx temporary: large fresh
  // buffers cost page faults that dominate this step.
  std::vector<float> out(nx * ny);
  parallelFor(
      int64_t(ny),
      [&](int64_t j) {
        thread_local std::vector<double> row;
        row.resize(size_t(nu_));
        const double* w = &wv[4 * size_t(j)];
        const double* c0 = &c_[size_t(nu_) * size_t(kv[size_t(j)])];
        const size_t n = size_t(nu_);
        for (size_t k = 0; k < n; ++k)
          row[k] = w[0] * c0[k] + w[1] * c0[k + n] + w[2] * c0[k + 2 * n] + w[3] * c0[k + 3 * n];
        float* o = &out[nx * size_t(j)];
        for (size_t i = 0; i < nx; ++i) {
          const double* wi = &wu[4 * i];
          const double* r = &row[size_t(ku[i])];
          o[i] = float(wi[0] * r[0] + wi[1] * r[1] + wi[2] * r[2] + wi[3] * r[3]);
        }
      },
      16);
  return out;
}

}  // namespace voxcam::relief
