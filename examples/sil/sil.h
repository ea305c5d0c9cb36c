/* sil.h: the marc-sil/1 protocol for a controller in C (docs/sil.md), header only.
 *
 * The program reads marc's hello from stdin, answers its own, then for every message
 * (48 bytes, every Ty) writes one torque (8 bytes), until end of file on stdin. All I/O is
 * read(2) and write(2) on file descriptors 0 and 1: no stdio buffering between the two.
 * Diagnostics go to stderr, which marc keeps in <run folder>/<controller>.stderr.
 */
#ifndef SIL_H
#define SIL_H

#include <errno.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#if !defined(__BYTE_ORDER__) || __BYTE_ORDER__ != __ORDER_LITTLE_ENDIAN__
#error "marc-sil/1 messages are little-endian: this sketch copies them as they are"
#endif

#define SIL_PROTOCOL "marc-sil/1"

typedef struct {                 /* marc's hello, SI units */
    double Tu, Ty, Tr, T_rls;    /* periods [s] */
    double J, D, U;              /* nominal model [kg m^2], [N m s/rad], [N m] */
    double torque_limit;         /* [N m] */
    double seed;
    double start, amplitude;     /* trajectory [rad] */
    double move_time, dwell;     /* trajectory [s] */
} sil_hello;

typedef struct {                 /* one message from marc */
    uint64_t k;                  /* tick (t = k Tu) */
    double t, y, theta_d, omega_d, alpha_d;   /* [s], [rad], [rad], [rad/s], [rad/s^2] */
} sil_message;

/* The number after "key": in a hello line (NAN if absent). marc writes each key once, at
 * any depth, and numbers in shortest round-trip form, so strtod reads them exactly. */
static inline double sil_number(const char *line, const char *key)
{
    char quoted[64];
    snprintf(quoted, sizeof quoted, "\"%s\"", key);
    const char *p = strstr(line, quoted);
    if (!p)
        return NAN;
    p += strlen(quoted);
    while (*p == ' ' || *p == ':')
        p++;
    char *end;
    double v = strtod(p, &end);
    return end == p ? NAN : v;
}

/* Read marc's hello (one line) into h; 0 on success, -1 with a line on stderr. */
static inline int sil_read_hello(sil_hello *h, const char *program)
{
    char line[65536];
    size_t n = 0;
    for (;;) {                   /* byte by byte: never read past the line */
        ssize_t r = read(0, line + n, 1);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0 || n + 2 >= sizeof line) {
            fprintf(stderr, "%s: no hello line on stdin\n", program);
            return -1;
        }
        if (line[n] == '\n')
            break;
        n++;
    }
    line[n] = '\0';
    if (!strstr(line, "\"protocol\"") || !strstr(line, "\"" SIL_PROTOCOL "\"")) {
        fprintf(stderr, "%s: the hello is not " SIL_PROTOCOL ": %.80s\n", program, line);
        return -1;
    }
    double *field[] = {&h->Tu, &h->Ty, &h->Tr, &h->T_rls, &h->J, &h->D, &h->U,
                       &h->torque_limit, &h->seed, &h->start, &h->amplitude,
                       &h->move_time, &h->dwell};
    const char *key[] = {"Tu", "Ty", "Tr", "T_rls", "J", "D", "U", "torque_limit", "seed",
                         "start", "amplitude", "move_time", "dwell"};
    for (size_t i = 0; i < sizeof key / sizeof *key; i++) {
        *field[i] = sil_number(line, key[i]);
        if (isnan(*field[i])) {
            fprintf(stderr, "%s: the hello has no number \"%s\"\n", program, key[i]);
            return -1;
        }
    }
    return 0;
}

static inline int sil_write_all(const void *data, size_t size)
{
    const char *p = data;
    while (size) {
        ssize_t w = write(1, p, size);
        if (w < 0 && errno == EINTR)
            continue;
        if (w <= 0)
            return -1;
        p += w;
        size -= (size_t)w;
    }
    return 0;
}

/* Answer the hello with this program's name (no quotes or backslashes in it). */
static inline int sil_answer_hello(const char *name)
{
    char line[256];
    int n = snprintf(line, sizeof line, "{\"protocol\": \"" SIL_PROTOCOL "\", \"name\": \"%s\"}\n",
                     name);
    return n > 0 && (size_t)n < sizeof line ? sil_write_all(line, (size_t)n) : -1;
}

/* The next message: 1, 0 at end of file (bye), -1 on a short read or an error. */
static inline int sil_read_message(sil_message *m)
{
    unsigned char buf[48];
    size_t n = 0;
    while (n < sizeof buf) {
        ssize_t r = read(0, buf + n, sizeof buf - n);
        if (r < 0 && errno == EINTR)
            continue;
        if (r <= 0)
            return n == 0 && r == 0 ? 0 : -1;
        n += (size_t)r;
    }
    memcpy(&m->k, buf, 8);
    memcpy(&m->t, buf + 8, 40);
    return 1;
}

/* Answer a message with the total torque [N m]. */
static inline int sil_write_torque(double u)
{
    return sil_write_all(&u, sizeof u);
}

/* The reference at time t [s] (marc.trajectory.SCurve.sample, term by term): the periodic
 * quintic move start -> start + amplitude in move_time, dwell, back, dwell. */
static inline void sil_reference(const sil_hello *h, double t, double *theta, double *omega)
{
    double T = h->move_time, half = h->move_time + h->dwell, period = 2.0 * half;
    double phase = fmod(t, period);
    if (phase < 0.0)
        phase += period;
    int back = phase >= half;
    double local = back ? phase - half : phase;
    double tau = local / T;
    tau = tau < 0.0 ? 0.0 : (tau > 1.0 ? 1.0 : tau);
    double s = pow(tau, 3.0) * (10.0 + tau * (-15.0 + 6.0 * tau));
    double ds = local < T ? 30.0 * (tau * tau) * ((1.0 - tau) * (1.0 - tau)) / T : 0.0;
    *theta = h->start + h->amplitude * (back ? 1.0 - s : s);
    *omega = (back ? -1.0 : 1.0) * h->amplitude * ds;
}

#endif
