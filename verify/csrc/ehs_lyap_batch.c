#include "ehs_lyap_batch.h"

#include "ehs_sim.h"

void ehs_lyapunov_along(int quad, long n, const double *log, const double *W1s,
                        const double *W2s, const double *k, double *out)
{
    const int width = EHS_LOG_WIDTH;
    long i;
    for (i = 0; i < n; ++i) {
        const double *row = log + i * width;
        const double *W1 = row + EHS_LOG_W1, *W2 = row + EHS_LOG_W2;
        double *o = out + i * EHS_LYAPUNOV_NOUT;
        if (quad) {
            ehs_lyapunov_quad(row + EHS_LOG_X, row + EHS_LOG_YD, W1, W2, W1s, W2s, k, row[EHS_LOG_T],
                              row[EHS_LOG_U], o);
        } else {
            ehs_lyapunov_log(row + EHS_LOG_X, row + EHS_LOG_YD, W1, W2, W1s, W2s, k, row[EHS_LOG_T],
                             row[EHS_LOG_U], o);
        }
    }
}
