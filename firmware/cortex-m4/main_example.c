/*
 * main_example.c -- how a firmware calls the generated controller (generated/c_f32/pam_ftc.h).
 *
 * A fixed-rate control loop: pam_ftc_init() once (it validates the gains and derives their
 * constants), then every sample period ts it reads the joint (angle, velocity), evaluates the
 * reference, calls pam_ftc_step() and writes the two valve voltages pam_ftc_valve_voltages() makes of
 * its command (eqs 2-3: muscle 1, the one that pulls theta positive, gets u0 + c_u*v, muscle 2
 * u0 - c_u*v, each within the valve's range). Gains changed at run time would go through
 * pam_ftc_set_gains(), which keeps the estimates (and keeps the old gains if it refuses).
 * The hardware access is stubbed (sensor_read, valve_write, a crude plant model standing in
 * for the joint) so that the program builds and runs on QEMU's mps2-an386 with startup.c /
 * an386.ld; replace the stubs with the board's ADC/encoder and DAC/valve drivers. The same file
 * builds with the double controller (generated/c) and for the Cortex-M3 (mps2-an385): the target
 * matrix of python -m firmware build takes the caller's stack frame from it.
 *
 * Timing: SysTick is programmed for one sample period and the loop polls its COUNTFLAG (no
 * interrupt). On a real board run the loop from the timer interrupt or an RTOS task instead, and
 * keep pam_ftc_step's worst-case execution time (python -m firmware pil reports it in
 * instructions) well inside the period.
 *
 * The scenario -- the reference y_d = A cos(omega t), the stub joint's start and the sample period --
 * comes from the params file through the build (python -m firmware build passes -D
 * PAM_EXAMPLE_YD_AMPLITUDE, PAM_EXAMPLE_YD_OMEGA [rad/s], PAM_EXAMPLE_X1_0 [rad],
 * PAM_EXAMPLE_X2_0 [rad/s] and PAM_EXAMPLE_TS [s], each a float literal); none is written here.
 * PAM_EXAMPLE_TS must equal the ts that pam_ftc_gains_default() holds, i.e. the controller must
 * have been generated from the same params file.
 *
 * Error handling follows the contract in pam_ftc.h: on any error code the controller has already
 * written the safe command v = 0 (except PAM_FTC_ERR_ARG, which writes nothing) and left the
 * estimates untouched, so the loop applies out.v in every case (v = 0: both valves at u0) and only
 * decides what to do next.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>

#include "pam_ftc.h"

#if !defined(PAM_EXAMPLE_YD_AMPLITUDE) || !defined(PAM_EXAMPLE_YD_OMEGA) || \
    !defined(PAM_EXAMPLE_X1_0) || !defined(PAM_EXAMPLE_X2_0) || !defined(PAM_EXAMPLE_TS)
#error "define PAM_EXAMPLE_YD_AMPLITUDE, _YD_OMEGA, _X1_0, _X2_0 and _TS from the params file (python -m firmware build does)"
#endif

#define CORE_CLOCK_HZ 25000000u   /* the AN386's CPU clock (QEMU models 25 MHz) */

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_COUNTFLAG (1u << 16)

#ifndef EXAMPLE_SAMPLES
#define EXAMPLE_SAMPLES 500u      /* on the emulator: run this many samples, then exit; 0 = run forever
                                     (python -m firmware build passes fewer for a long sample period) */
#endif
#define MAX_CONSECUTIVE_FAULTS 10u
#define VALVE_MUSCLE_1 0          /* DAC channel of muscle 1's valve (u_l1: pulls theta positive) */
#define VALVE_MUSCLE_2 1          /* DAC channel of muscle 2's valve (u_l2) */

typedef struct {
    float x1, x2;                 /* [rad], [rad/s] */
} joint_measurement;

/* ---- stubs: replace with the board's drivers ------------------------------------------- */

/* the stub's joint: a damped double integrator, started where the params file starts the joint */
static float plant_x1 = (PAM_EXAMPLE_X1_0), plant_x2 = (PAM_EXAMPLE_X2_0);

/* the stub's valves: the voltage last written to each DAC channel, at rest u0 */
static float valve_volts[2] = {(float)(PAM_FTC_U0), (float)(PAM_FTC_U0)};

static int sensor_read(joint_measurement *m)
{
    m->x1 = plant_x1;
    m->x2 = plant_x2;
    return 1;                     /* 0 would mean: no valid sample (e.g. encoder fault) */
}

static void valve_write(int channel, float volts)
{
    valve_volts[channel] = volts; /* a board writes the valve's DAC here (0..10 V, 4..20 mA, ...) */
}

/* The stub joint over one sample: muscle 1's valve above muscle 2's turns it positive. */
static void plant_advance(float ts)
{
    const float u = (valve_volts[VALVE_MUSCLE_1] - valve_volts[VALVE_MUSCLE_2]) / (float)(PAM_FTC_C_U);
    float a = u - 1.0f * plant_x2 - 4.0f * plant_x1;          /* stub dynamics, not the paper's */
    plant_x1 += ts * plant_x2;
    plant_x2 += ts * a;
}

static void actuator_safe(void)
{
    /* e.g. vent both muscles / close the proportional valves */
}

/* ---- timing ------------------------------------------------------------------------------ */

static void sample_timer_start(float ts)
{
    /* SysTick's reload is 24 bits: a period beyond 2^24 clocks is cut to that (0.67 s here) */
    const float ticks = (float)CORE_CLOCK_HZ * ts + 0.5f;
    const uint32_t reload = ticks < 2.0f ? 1u : ticks >= 16777216.0f ? 0x00FFFFFFu : (uint32_t)ticks - 1u;
    SYST_CSR = 0u;
    SYST_RVR = reload;
    SYST_CVR = 0u;
    SYST_CSR = (1u << 2) | 1u;    /* processor clock, enable, no interrupt */
}

static void sample_timer_wait(void)
{
    while ((SYST_CSR & SYST_COUNTFLAG) == 0u) {
    }
}

/* ---- the control loop ---------------------------------------------------------------------- */

int main(void)
{
    pam_ftc_gains gains;
    pam_ftc_state state;
    pam_ftc_input in;
    pam_ftc_output out;
    pam_ftc_real u_l1, u_l2;
    joint_measurement m;
    uint32_t k, faults = 0u, consecutive = 0u;
    int rc;

    pam_ftc_gains_default(&gains);        /* the params file's gains, incl. ts = sample period */
    if ((float)gains.ts != (PAM_EXAMPLE_TS)) {   /* (float): the double build's ts is a double */
        /* the controller was generated from another params file than this build's scenario */
        actuator_safe();
        printf("pam_ftc_gains_default: ts = %d us, the build's sample period %d us: not the same params file\n",
               (int)(1e6f * gains.ts), (int)(1e6f * (PAM_EXAMPLE_TS)));
        return 1;
    }
    rc = pam_ftc_init(&state, &gains);    /* gains validated and derived once; p_hat(0), G_hat(0) */
    if (rc != PAM_FTC_OK) {
        /* PAM_FTC_ERR_GAINS: a configuration error, not a run-time event: never start. */
        actuator_safe();
        printf("pam_ftc_init failed: %d\n", rc);
        return 1;
    }
    sample_timer_start(gains.ts);

    for (k = 0u; EXAMPLE_SAMPLES == 0u || k < EXAMPLE_SAMPLES; ++k) {
        const float t = (float)k * gains.ts;
        const float a = (PAM_EXAMPLE_YD_AMPLITUDE);
        const float w = (PAM_EXAMPLE_YD_OMEGA);
        sample_timer_wait();

        if (!sensor_read(&m)) {
            m.x1 = m.x2 = NAN;            /* let the controller reject it (PAM_FTC_ERR_INPUT) */
        }
        in.x1 = m.x1;
        in.x2 = m.x2;
        in.yd = a * cosf(w * t);          /* y_d = A cos(omega t) and its derivatives */
        in.yd_dot = -a * w * sinf(w * t);
        in.yd_ddot = -a * w * w * cosf(w * t);

        rc = pam_ftc_step(&state, &in, &out);
        switch (rc) {
        case PAM_FTC_OK:
            consecutive = 0u;
            break;
        case PAM_FTC_ERR_INPUT:           /* a bad sample (NaN/inf measurement): out.v = 0 */
        case PAM_FTC_ERR_RANGE:           /* finite inputs, non-finite result: out.v = 0,
                                             estimates not advanced */
            ++faults;
            ++consecutive;
            break;
        case PAM_FTC_ERR_STATE:           /* the estimates were corrupted (e.g. a RAM upset):
                                             restart the adaptation from p_hat(0), G_hat(0) */
            ++faults;
            ++consecutive;
            (void)pam_ftc_init(&state, &gains);   /* the gains are still valid: cannot fail */
            break;
        default:                          /* PAM_FTC_ERR_GAINS (no valid gains in the state) /
                                             _ARG: a programming error */
            actuator_safe();
            printf("pam_ftc_step: unrecoverable error %d at sample %lu\n", rc, (unsigned long)k);
            return 1;
        }
        if (consecutive >= MAX_CONSECUTIVE_FAULTS) {
            actuator_safe();              /* persistent sensor fault: stop, report */
            printf("pam_ftc_step: %lu consecutive errors, last %d, stopping\n",
                   (unsigned long)consecutive, rc);
            return 1;
        }
        if (rc != PAM_FTC_OK) {
            out.v = 0.0f;                 /* already so by contract; explicit for ERR_ARG */
        }
        /* out.v is the differential command u of eqs (2)-(3): the valves get u0 +- c_u*u, each limited
           to their range [PAM_FTC_U_L_MIN, PAM_FTC_U_L_MAX] (the control law itself is unbounded) */
        if (pam_ftc_valve_voltages(&out, &u_l1, &u_l2) != PAM_FTC_OK) {
            actuator_safe();              /* cannot happen: out.v is finite after every step */
            printf("pam_ftc_valve_voltages: command not finite at sample %lu\n", (unsigned long)k);
            return 1;
        }
        valve_write(VALVE_MUSCLE_1, (float)u_l1);
        valve_write(VALVE_MUSCLE_2, (float)u_l2);
        plant_advance(gains.ts);
    }
    printf("example: %lu samples, %lu controller errors, x1 = %d mrad, s = %d mrad/s\n",
           (unsigned long)k, (unsigned long)faults, (int)(1000.0f * plant_x1),
           (int)(1000.0f * out.s));
    return 0;
}
