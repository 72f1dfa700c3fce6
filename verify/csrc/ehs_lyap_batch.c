#include "ehs_lyap_batch.h"

#include "ehs_ctrl.h"
#include "ehs_lyapunov.h"
#include "ehs_sim.h"

void ehs_lyapunov_along(int quad, long n, const double *log, const double *W1s,
                        const double *W2s, const double *k, double *out)
{
    const int width = EHS_SIM_LOG_WIDTH(EHS_CTRL_N1, EHS_CTRL_N2);
    long i;
    for (i = 0; i < n; ++i) {
        const double *row = log + i * width;
        const double *W1 = row + 13, *W2 = row + 13 + EHS_CTRL_N1;
        double *o = out + i * EHS_LYAPUNOV_NOUT;
        if (quad) {
            ehs_lyapunov_quad(row + 1, row + 4, W1, W2, W1s, W2s, k, row[0], row[8], o);
        } else {
            ehs_lyapunov_log(row + 1, row + 4, W1, W2, W1s, W2s, k, row[0], row[8], o);
        }
    }
}
