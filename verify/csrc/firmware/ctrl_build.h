/* Which generated controller a test image links: -DEHS_FW_F32 for the float build, otherwise
 * the double build. CTRL(step) names that build's function, ctrl_real its real type. */
#ifndef CTRL_BUILD_H
#define CTRL_BUILD_H

#if defined(EHS_FW_F32)
#include "ehs_ctrl_f32.h"
#define CTRL(name) ehs_ctrl_f32_##name
#define CTRL_N1 EHS_CTRL_F32_N1
#define CTRL_N2 EHS_CTRL_F32_N2
typedef ehs_ctrl_f32_real ctrl_real;
#else
#include "ehs_ctrl.h"
#define CTRL(name) ehs_ctrl_##name
#define CTRL_N1 EHS_CTRL_N1
#define CTRL_N2 EHS_CTRL_N2
typedef ehs_ctrl_real ctrl_real;
#endif

#endif
