/* alg1_ctrl: the paper's MARC Algorithm I without adaptation (marc's kind: marc,
 * algorithm: 1) as a marc-sil/1 program (docs/sil.md): lifted PTC on the linear part of
 * eq. 3 plus the MNC of eq. 13 as feedforward, PID on the nominal output as feedback.
 *
 *   cc -O2 -std=c11 -Wall -ffp-contract=off -o build/alg1_ctrl alg1_ctrl.c -lm
 *   alg1_ctrl [--pole RAD_PER_S] [--tau S]    (defaults 10 pi, 1e-3: marc's)
 *
 * The frame at tick k (every Tr = 2 Tu) needs the desired state at k + 2, which no message
 * carries: the program evaluates the reference itself from the hello's "trajectory".
 */
#include "sil.h"
#include "control.h"

int main(int argc, char **argv)
{
    double pole, tau;
    sil_hello h;
    if (control_options(argc, argv, &pole, &tau) || sil_read_hello(&h, argv[0]))
        return 2;
    if (fabs(h.Ty - h.Tu) > 1e-12 * h.Tu || fabs(h.Tr - 2.0 * h.Tu) > 1e-12 * h.Tu) {
        fprintf(stderr, "%s: needs Ty = Tu and Tr = 2 Tu (got Tu %g, Ty %g, Tr %g s)\n",
                argv[0], h.Tu, h.Ty, h.Tr);
        return 2;
    }
    pid_state pid;
    pid_init(&pid, h.J, h.D, pole, h.Ty, tau, h.torque_limit);
    double Ad[4], Bd[2];
    zoh(0.0, 1.0, 0.0, -h.D / h.J, 0.0, 1.0 / h.J, h.Tu, Ad, Bd);       /* eq. 9 */
    ptc_t ptc;
    ptc_init(&ptc, Ad, Bd);                                              /* eq. 10 */
    if (sil_answer_hello("alg1_ctrl (C, marc-sil example)"))
        return 1;
    double u_ff[2] = {0.0, 0.0}, y0[2] = {0.0, 0.0};
    sil_message m;
    int got;
    while ((got = sil_read_message(&m)) == 1) {
        unsigned j = (unsigned)(m.k % 2);
        if (j == 0) {                                   /* frame instant: eqs. 11 and 13 */
            double theta2, omega2, u0, u1, y1;
            sil_reference(&h, (double)(m.k + 2) * h.Tu, &theta2, &omega2);
            ptc_frame(&ptc, m.theta_d, m.omega_d, theta2, omega2, &u0, &u1, &y1);
            u_ff[0] = u0 + h.U * sin(m.theta_d);
            u_ff[1] = u1 + h.U * sin(theta2);
            y0[0] = m.theta_d;
            y0[1] = y1;
        }
        double u_fb = pid_update(&pid, y0[j] - m.y, u_ff[j]);
        if (sil_write_torque(u_ff[j] + u_fb))
            return 1;
    }
    if (got < 0) {
        fprintf(stderr, "%s: short read on stdin\n", argv[0]);
        return 1;
    }
    return 0;                                           /* end of file: bye */
}
