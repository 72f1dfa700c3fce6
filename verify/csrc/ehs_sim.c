#include "ehs_sim.h"

#include <math.h>
#include <stddef.h>

#include "ehs_plant.h"

#define SIM_FN ehs_sim_run
#define SIM_FN_MODEL ehs_sim_run_model
#define SIM_FN_CONT ehs_sim_run_continuous
#define SIM_RATE rate_log
#define SIM_LAW ehs_ctrl_law
#define SIM_CTRL_T ehs_ctrl_t
#define SIM_INPUT_T ehs_ctrl_input_t
#define SIM_OUTPUT_T ehs_ctrl_output_t
#define SIM_STEP ehs_ctrl_step
#define SIM_REAL ehs_ctrl_real
#define SIM_N1 EHS_CTRL_N1
#define SIM_N2 EHS_CTRL_N2
#include "ehs_sim_impl.h"
#undef SIM_FN
#undef SIM_FN_MODEL
#undef SIM_FN_CONT
#undef SIM_RATE
#undef SIM_LAW
#undef SIM_CTRL_T
#undef SIM_INPUT_T
#undef SIM_OUTPUT_T
#undef SIM_STEP
#undef SIM_REAL
#undef SIM_N1
#undef SIM_N2

#define SIM_FN ehs_sim_run_quad
#define SIM_FN_MODEL ehs_sim_run_quad_model
#define SIM_FN_CONT ehs_sim_run_quad_continuous
#define SIM_RATE rate_quad
#define SIM_LAW ehs_ctrl_quad_law
#define SIM_CTRL_T ehs_ctrl_quad_t
#define SIM_INPUT_T ehs_ctrl_quad_input_t
#define SIM_OUTPUT_T ehs_ctrl_quad_output_t
#define SIM_STEP ehs_ctrl_quad_step
#define SIM_REAL ehs_ctrl_quad_real
#define SIM_N1 EHS_CTRL_QUAD_N1
#define SIM_N2 EHS_CTRL_QUAD_N2
#include "ehs_sim_impl.h"
#undef SIM_FN
#undef SIM_FN_MODEL
#undef SIM_FN_CONT
#undef SIM_RATE
#undef SIM_LAW
#undef SIM_CTRL_T
#undef SIM_INPUT_T
#undef SIM_OUTPUT_T
#undef SIM_STEP
#undef SIM_REAL
#undef SIM_N1
#undef SIM_N2

/* the float build, sampled loop only: what a single-precision FPU runs */
#define SIM_FN_MODEL ehs_sim_run_f32_model
#define SIM_CTRL_T ehs_ctrl_f32_t
#define SIM_INPUT_T ehs_ctrl_f32_input_t
#define SIM_OUTPUT_T ehs_ctrl_f32_output_t
#define SIM_STEP ehs_ctrl_f32_step
#define SIM_REAL ehs_ctrl_f32_real
#define SIM_N1 EHS_CTRL_F32_N1
#define SIM_N2 EHS_CTRL_F32_N2
#include "ehs_sim_impl.h"
