/* pid_ctrl: the paper's PID (marc's kind: pid) as a marc-sil/1 program (docs/sil.md).
 *
 *   cc -O2 -std=c11 -Wall -ffp-contract=off -o build/pid_ctrl pid_ctrl.c -lm
 *   pid_ctrl [--pole RAD_PER_S] [--tau S]     (defaults 10 pi, 1e-3: marc's)
 *
 * Every message is a fresh sample (every Ty): PID on theta_d - y, placed on the nominal
 * model of the hello and discretized at Ty.
 */
#include "sil.h"
#include "control.h"

int main(int argc, char **argv)
{
    double pole, tau;
    sil_hello h;
    if (control_options(argc, argv, &pole, &tau) || sil_read_hello(&h, argv[0]))
        return 2;
    pid_state pid;
    pid_init(&pid, h.J, h.D, pole, h.Ty, tau, h.torque_limit);
    if (sil_answer_hello("pid_ctrl (C, marc-sil example)"))
        return 1;
    sil_message m;
    int got;
    while ((got = sil_read_message(&m)) == 1)
        if (sil_write_torque(pid_update(&pid, m.theta_d - m.y, 0.0)))
            return 1;
    if (got < 0) {
        fprintf(stderr, "%s: short read on stdin\n", argv[0]);
        return 1;
    }
    return 0;                                   /* end of file: bye */
}
