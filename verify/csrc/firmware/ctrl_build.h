/* Which generated controller a test image links: -DEHS_FW_F32 for the float build, otherwise
 * the double build (ehs_binding.h names both by role). CTRL(step) names that build's
 * function, ctrl_real its real type. */
#ifndef CTRL_BUILD_H
#define CTRL_BUILD_H

#include "ehs_binding.h"

#if defined(EHS_FW_F32)
#define CTRL(name) ROLE_F32(name)
#else
#define CTRL(name) ROLE_LOG(name)
#endif
#define CTRL_N1 EHS_N1
#define CTRL_N2 EHS_N2
typedef CTRL(real) ctrl_real;

#endif
