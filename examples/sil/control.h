/* control.h: the paper's PID and Algorithm I feedforward in C, header only, term by term
 * as marc computes them (marc/control/pid.py, ptc.py, feedforward.py), so that a run
 * through the pipe matches marc's own PID and I.
 */
#ifndef CONTROL_H
#define CONTROL_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ---- PID by pole placement (paper 4.1; marc/control/pid.py) -------------------------
 * Triple closed-loop pole at -omega on 1 / (J s^2 + D s): Kp = 3 J omega^2,
 * Ki = J omega^3, Kd = 3 J omega - D; integrator and filtered derivative Kd s / (tau s + 1)
 * by Tustin at the sampling period T; anti-windup by conditional integration. */
typedef struct {
    double Kp, ki, ad, bd, u_max;
    double integral, derivative, e_prev;
    int started;
} pid_state;

static inline void pid_init(pid_state *p, double J, double D, double omega, double T, double tau,
                     double u_max)
{
    double Kp = 3.0 * J * pow(omega, 2.0), Ki = J * pow(omega, 3.0), Kd = 3.0 * J * omega - D;
    p->Kp = Kp;
    p->ki = 0.5 * Ki * T;
    p->ad = (2.0 * tau - T) / (2.0 * tau + T);
    p->bd = 2.0 * Kd / (2.0 * tau + T);
    p->u_max = u_max;
    p->integral = p->derivative = p->e_prev = 0.0;
    p->started = 0;
}

/* Feedback torque for the error e [rad]; u_ff, the feedforward added to it, only enters
 * the anti-windup test. */
static inline double pid_update(pid_state *p, double e, double u_ff)
{
    double e_prev = p->started ? p->e_prev : e;
    p->derivative = p->ad * p->derivative + p->bd * (e - e_prev);
    double integral = p->integral + p->ki * (e + e_prev);
    double u = p->Kp * e + integral + p->derivative;
    double total = u + u_ff;
    if ((total > p->u_max && e > 0.0) || (total < -p->u_max && e < 0.0))
        u -= integral - p->integral;             /* hold the integrator */
    else
        p->integral = integral;
    p->e_prev = e;
    p->started = 1;
    return u;
}

/* ---- exact ZOH of a 2x2 system (eq. 9; marc/control/ptc.py zoh) ----------------------
 * Ad = exp(A T), Bd = int_0^T exp(A s) ds B by a 12-term Taylor series on T / 2^q, with
 * q squarings so that ||A|| T / 2^q < 0.05. */
static inline void zoh(double a11, double a12, double a21, double a22, double b1, double b2,
                double T, double Ad[4], double Bd[2])
{
    double norm = fmax(fabs(a11) + fabs(a12), fabs(a21) + fabs(a22)) * T;
    int squarings = norm > 0.05 ? (int)ceil(log2(norm / 0.05)) : 0;
    if (squarings < 0)
        squarings = 0;
    double t = T / pow(2.0, squarings);
    double p11 = 1.0, p12 = 0.0, p21 = 0.0, p22 = 1.0;
    double f11 = 1.0, f12 = 0.0, f21 = 0.0, f22 = 1.0;
    double g11 = t, g12 = 0.0, g21 = 0.0, g22 = t;
    for (int n = 1; n < 12; n++) {
        double s = t / n;
        double q11 = (p11 * a11 + p12 * a21) * s, q12 = (p11 * a12 + p12 * a22) * s;
        double q21 = (p21 * a11 + p22 * a21) * s, q22 = (p21 * a12 + p22 * a22) * s;
        p11 = q11; p12 = q12; p21 = q21; p22 = q22;
        f11 += p11; f12 += p12; f21 += p21; f22 += p22;
        double w = t / (n + 1);
        g11 += p11 * w; g12 += p12 * w; g21 += p21 * w; g22 += p22 * w;
    }
    double h1 = g11 * b1 + g12 * b2, h2 = g21 * b1 + g22 * b2;
    for (int i = 0; i < squarings; i++) {
        double k1 = f11 * h1 + f12 * h2 + h1, k2 = f21 * h1 + f22 * h2 + h2;
        h1 = k1; h2 = k2;
        double e11 = f11 * f11 + f12 * f21, e12 = f11 * f12 + f12 * f22;
        double e21 = f21 * f11 + f22 * f21, e22 = f21 * f12 + f22 * f22;
        f11 = e11; f12 = e12; f21 = e21; f22 = e22;
    }
    Ad[0] = f11; Ad[1] = f12; Ad[2] = f21; Ad[3] = f22;
    Bd[0] = h1; Bd[1] = h2;
}

/* ---- lifted PTC over Tr = 2 Tu (eqs. 10-11; marc/control/ptc.py LiftedPtc) ----------- */
typedef struct {
    double A[4], Binv[4], c11, c12, cb;
} ptc_t;

static inline void ptc_init(ptc_t *p, const double Ad[4], const double Bd[2])
{
    double d11 = Ad[0], d12 = Ad[1], d21 = Ad[2], d22 = Ad[3], b1 = Bd[0], b2 = Bd[1];
    p->A[0] = d11 * d11 + d12 * d21;
    p->A[1] = d11 * d12 + d12 * d22;
    p->A[2] = d21 * d11 + d22 * d21;
    p->A[3] = d21 * d12 + d22 * d22;
    double B11 = d11 * b1 + d12 * b2, B21 = d21 * b1 + d22 * b2, B12 = b1, B22 = b2;
    double det = B11 * B22 - B12 * B21;
    p->Binv[0] = B22 / det;
    p->Binv[1] = -B12 / det;
    p->Binv[2] = -B21 / det;
    p->Binv[3] = B11 / det;
    p->c11 = d11;
    p->c12 = d12;
    p->cb = b1;
}

/* The frame's torques u0, u1 from the desired states (x0, v0) now and (x1, v1) at the
 * next frame instant, and the nominal output y1 at its second tick. */
static inline void ptc_frame(const ptc_t *p, double x0, double v0, double x1, double v1,
                      double *u0, double *u1, double *y1)
{
    double r1 = x1 - p->A[0] * x0 - p->A[1] * v0;
    double r2 = v1 - p->A[2] * x0 - p->A[3] * v0;
    *u0 = p->Binv[0] * r1 + p->Binv[1] * r2;
    *u1 = p->Binv[2] * r1 + p->Binv[3] * r2;
    *y1 = p->c11 * x0 + p->c12 * v0 + p->cb * *u0;
}

/* ---- command-line options ----------------------------------------------------------- */
/* --pole OMEGA [rad/s] (default 10 pi) and --tau TAU [s] (default 1e-3); 0, or -1 with a
 * line on stderr. */
static inline int control_options(int argc, char **argv, double *pole, double *tau)
{
    *pole = 10.0 * M_PI;
    *tau = 1e-3;
    for (int i = 1; i < argc; i++) {
        double *target = !strcmp(argv[i], "--pole") ? pole : !strcmp(argv[i], "--tau") ? tau : 0;
        char *end = 0;
        if (!target || i + 1 >= argc || (*target = strtod(argv[++i], &end), *end) || *target <= 0) {
            fprintf(stderr, "%s: usage: %s [--pole RAD_PER_S] [--tau S] (positive numbers)\n",
                    argv[0], argv[0]);
            return -1;
        }
    }
    return 0;
}

#endif
