/* The Lyapunov certificate along a simulator log (ehs_sim.h layout), one C call, judging the
 * u the log recorded as applied.
 * quad: 0 for the log-barrier design, 1 for the quadratic one; n: rows of log;
 * W1s, W2s: in, the ideal weights; k: in, kernel parameters; out: out, n x EHS_LYAPUNOV_NOUT. */
#ifndef EHS_LYAP_BATCH_H
#define EHS_LYAP_BATCH_H

void ehs_lyapunov_along(int quad, long n, const double *log, const double *W1s,
                        const double *W2s, const double *k, double *out);

#endif
