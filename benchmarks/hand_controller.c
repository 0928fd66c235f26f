/*
 * The paper's controller written by hand in C99: the floor the exported
 * code is measured against (benchmarks/bench_export_c.py).
 *
 * Section 5 of the paper: the plant (25) (rho = 2, m = 2, q = 1), the
 * design values (26) (c1 = c2 = 60, Gamma = 5e-4, Gamma_k = 1e-4 I,
 * a_hat(0) = 1.5, k_hat(0) = [0.4, 0, 0]), the bounded high gain
 * exp(2.5 atan t) of (8), y_r = sin(3 t), Ts = 1 ms, and the update laws
 * (12)-(13) by forward Euler. What an engineer writes for a rig: the law
 * and the update, nothing else (no checks of finiteness, no diagnostics).
 *
 * hand_real is double, or float with -DHAND_FLOAT (time stays double).
 */
#include <math.h>

#include "hand_controller.h"

#ifdef HAND_FLOAT
#define R(v) v##f
#define SIN sinf
#define EXP expf
#else
#define R(v) v
#define SIN sin
#define EXP exp
#endif

void hand_init(hand_state *s)
{
    s->a_hat = R(1.5);
    s->k_hat[0] = R(0.4);
    s->k_hat[1] = R(0.0);
    s->k_hat[2] = R(0.0);
}

void hand_step(hand_state *s, double t, const hand_real x[], hand_real u[])
{
    const hand_real c1 = R(60.0), c2 = R(60.0), Gamma = R(5e-4), Gamma_k = R(1e-4);
    const hand_real Ts = R(1e-3);
    const hand_real x1 = x[0], x2 = x[1], a = s->a_hat;
    const hand_real k1 = s->k_hat[0], k21 = s->k_hat[1], k22 = s->k_hat[2];
    /* the reference and the gain, functions of time: in double */
    const double s3 = sin(3.0 * t), c3 = cos(3.0 * t);
    const hand_real yr0 = (hand_real)s3, yr1 = (hand_real)(3.0 * c3);
    const hand_real yr2 = (hand_real)(-9.0 * s3);
    const hand_real g = (hand_real)exp(2.5 * atan(t));
    /* (1), (5)-(11) */
    const hand_real phi1 = R(1.0) + x1 * x1, phi2 = R(1.0) + SIN(x1);
    const hand_real beta1 = R(1.9) + R(0.1) * SIN(x1), beta2 = EXP(x1);
    const hand_real delta = R(0.4) * x1 * x1;
    const hand_real z1 = x1 - yr0;
    const hand_real alpha1 = -c1 * z1 - phi1 * a;
    const hand_real da1_dx1 = -c1 - R(2.0) * x1 * a;
    const hand_real z2 = x2 - yr1 - alpha1;
    const hand_real omega2 = phi2 - da1_dx1 * phi1;
    const hand_real tau2 = phi1 * z1 + omega2 * z2;
    const hand_real alpha2 = -omega2 * a - z1 - c2 * z2 + yr2 + da1_dx1 * x2 + c1 * yr1
        - phi1 * Gamma * tau2
        - g * (R(1.0) + delta * delta + beta1 * beta1 + beta2 * beta2) * z2;
    const hand_real k_omega = k1 * alpha2 + k21 * beta1 + k22 * beta2;
    u[0] = k_omega / beta1;
    u[1] = k_omega / beta2;
    /* (12)-(13), forward Euler */
    s->a_hat = a + Ts * Gamma * tau2;
    s->k_hat[0] = k1 - Ts * Gamma_k * alpha2 * z2;
    s->k_hat[1] = k21 - Ts * Gamma_k * beta1 * z2;
    s->k_hat[2] = k22 - Ts * Gamma_k * beta2 * z2;
}
