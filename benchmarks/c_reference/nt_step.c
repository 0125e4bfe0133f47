/* Reference implementation of one interior staggered Nessyahu-Tadmor step of the
 * 1-D Savage-Hutter equations (the paper's (42)-(47)), the same arithmetic as
 * avaflow1d.solvers.noc for interior cells: minmod slopes, slope guard |h'| <= 2h,
 * Jacobian predictor, Coulomb friction as a threshold, sources at the quarter
 * points, draining-free interior (the limiter is inactive in smooth flow).
 *
 * It is the practical speed limit on this machine for the benchmarks; it is never
 * used by the package.  Build: cc -O3 -march=native -shared -fPIC nt_step.c -o nt_step.so
 */
#include <math.h>
#include <stddef.h>

static inline double minmod(double a, double b) {
    if (a * b <= 0.0) return 0.0;
    return fabs(a) < fabs(b) ? a : b;
}

static inline double friction(double m, double limit) {
    double a = fabs(m) - limit;
    if (a <= 0.0) return 0.0;
    return m > 0.0 ? a : -a;
}

/* n: cells with full stencil (input arrays have n + 2 entries: one neighbour each
 * side); output has n - 1 new cells between consecutive cells 1..n.
 * beta, drive, resist: constant coefficients (a plane track). */
void nt_step(size_t n, const double *h, const double *m, double *h_new, double *m_new,
             double *dh, double *dm, double *hs, double *ms,
             double dt, double dx, double beta, double drive, double resist) {
    const double lam = dt / dx, half = 0.5 * dt;
    for (size_t i = 1; i <= n; ++i) {
        double s = minmod(h[i] - h[i - 1], h[i + 1] - h[i]);
        double lim = 2.0 * h[i];
        if (s > lim) s = lim;
        if (s < -lim) s = -lim;
        double t = minmod(m[i] - m[i - 1], m[i + 1] - m[i]);
        dh[i] = s;
        dm[i] = t;
        double u = h[i] > 1e-12 ? m[i] / h[i] : 0.0;
        double ht = -t / dx;
        double mt = -((beta * h[i] - u * u) * s + 2.0 * u * t) / dx;
        double hp = h[i] + half * ht;
        hs[i] = hp > 0.0 ? hp : 0.0;
        ms[i] = friction(m[i] + half * (mt + h[i] * drive), half * h[i] * resist);
    }
    for (size_t i = 1; i < n; ++i) {
        size_t a = i, b = i + 1;
        double ua = hs[a] > 1e-12 ? ms[a] / hs[a] : 0.0;
        double ub = hs[b] > 1e-12 ? ms[b] / hs[b] : 0.0;
        double fa = ms[a] * ua + 0.5 * beta * hs[a] * hs[a];
        double fb = ms[b] * ub + 0.5 * beta * hs[b] * hs[b];
        h_new[i - 1] = 0.5 * (h[a] + h[b]) + 0.125 * (dh[a] - dh[b]) - lam * (ms[b] - ms[a]);
        double q1 = hs[a] + 0.25 * dh[a], q2 = hs[b] - 0.25 * dh[b];
        q1 = q1 > 0.0 ? q1 : 0.0;
        q2 = q2 > 0.0 ? q2 : 0.0;
        double mt = 0.5 * (m[a] + m[b]) + 0.125 * (dm[a] - dm[b]) - lam * (fb - fa)
                    + half * (q1 + q2) * drive;
        m_new[i - 1] = friction(mt, half * (q1 + q2) * resist);
    }
}
