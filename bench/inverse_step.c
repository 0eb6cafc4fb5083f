/* Copyright 2026 The piezo_mpi authors
 * SPDX-License-Identifier: Apache-2.0
 *
 * The limit row of make bench: Γ⁻¹'s per-sample recursion (piezo_hysteresis._kernels.inverse_steps,
 * Eq. 6) in plain C, compiled with -O3 -march=native by bench/run.py and called once over a whole
 * signal through ctypes, so that no per-call cost is counted. Not part of the package.
 */
#include <math.h>

static double clampd(double v, double lo, double hi) { return fmin(fmax(v, lo), hi); }

void inverse_steps(int n, const double *z, int m, double *q, int nc, double *creep,
                   const double *w_inv, const double *r_inv, const double *w_creep, const double *t,
                   const double *play_r, const double *creep_r, const double *creep_g, double x_c,
                   double lo, double hi, double max_step, double *last, double *x)
{
    double qn[64], play[64];
    for (int k = 0; k < n; ++k) {
        double v = z[k];
        for (int i = 0; i < nc; ++i) v -= w_creep[i] * creep[i];
        double xv = x_c;
        for (int i = 0; i < m; ++i) {
            qn[i] = clampd(q[i], v - r_inv[i], v + r_inv[i]);
            xv += w_inv[i] * qn[i];
        }
        double c = clampd(clampd(xv, *last - max_step, *last + max_step), lo, hi);
        if (c != xv) {                       /* clipped: z' follows what the actuator got */
            xv = c;
            double u = xv - x_c;
            for (int i = m - 1; i >= 0; --i) {   /* T upper-triangular: back substitution */
                double s = q[i];
                for (int j = i + 1; j < m; ++j) s -= t[i * m + j] * play[j];
                play[i] = s / t[i * m + i];
            }
            for (int i = 0; i < m; ++i) play[i] = fmax(u - play_r[i], fmin(u + play_r[i], play[i]));
            for (int i = 0; i < m; ++i) {
                double s = 0.0;
                for (int j = i; j < m; ++j) s += t[i * m + j] * play[j];
                q[i] = s;
            }
        } else {
            for (int i = 0; i < m; ++i) q[i] = qn[i];
        }
        double u_in = xv - x_c;
        for (int i = 0; i < nc; ++i) {
            double u = u_in - creep[i];
            creep[i] += (u - clampd(u, -creep_r[i], creep_r[i])) * creep_g[i];
        }
        *last = xv;
        x[k] = xv;
    }
}
