/// Every board of the grasp plant (host/csrc/plant_gripper.c) on its own crystal: the two velocity-sensor
/// boards' 120 Hz windows start at their seeded phases (so they are not in phase) and drift apart by their
/// seeded ppm difference; the gripper board's clock runs (1 + ppm·10⁻⁶) × plant time without rounding
/// drift; with independent_clocks 0 every board is on the plant clock, in phase.
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "plant_gripper.h"
#include "plant_test_util.h"

enum { MAX_WINDOWS = 2000, CHUNK_US = 50 };

static sg_plant_gripper_t g_plant;
static double g_t[2][MAX_WINDOWS];
static uint32_t g_n[2];

/// Runs `seconds` of plant time in 50 µs chunks and records the plant time of each board's window closes.
static void run_and_record(sg_plant_gripper_t *p, double seconds)
{
    g_n[0] = g_n[1] = 0;
    uint32_t seen[2] = {p->velsense[0].app.windows, p->velsense[1].app.windows};
    const uint64_t end = p->time_us + (uint64_t)(seconds * 1e6);
    while (p->time_us < end) {
        if (sg_plant_gripper_run(p, CHUNK_US) != 0) {
            SG_CHECK(0);
            return;
        }
        for (int i = 0; i < 2; i++) {
            if (p->velsense[i].app.windows != seen[i] && g_n[i] < MAX_WINDOWS) {
                g_t[i][g_n[i]++] = (double)p->time_us;
            }
            seen[i] = p->velsense[i].app.windows;
        }
    }
}

/// Least-squares line t[k] ≈ *intercept + slope·k; returns the slope, µs per window.
static double fit(const double *t, uint32_t n, double *intercept)
{
    double sk = 0.0, st = 0.0, skk = 0.0, skt = 0.0;
    for (uint32_t k = 0; k < n; k++) {
        sk += (double)k;
        st += t[k];
        skk += (double)k * (double)k;
        skt += (double)k * t[k];
    }
    const double dn = (double)n;
    const double b = (dn * skt - sk * st) / (dn * skk - sk * sk);
    *intercept = (st - b * sk) / dn;
    return b;
}

static void boot(uint64_t seed, uint8_t independent)
{
    sg_plant_gripper_config_t cfg;
    sg_plant_gripper_default_config(&cfg);
    cfg.seed = seed;
    cfg.independent_clocks = independent;
    SG_CHECK(sg_plant_gripper_init(&g_plant, &cfg, NULL, 0.06f, NULL) == 0);
    sg_plant_object_config_t ocfg;
    SG_CHECK(sg_plant_object_preset("wood", &ocfg) == SG_OK);
    sg_plant_error_t err;
    SG_CHECK(sg_plant_gripper_set_object(&g_plant, &ocfg, &err) == SG_OK);
    SG_CHECK(sg_plant_gripper_add_velsense(&g_plant) == SG_OK);
}

static void test_independent_clocks(void)
{
    boot(3, 1);
    const sg_plant_gripper_t *p = &g_plant;
    const double ppm0 = p->clock[1].ppm, ppm1 = p->clock[2].ppm, ppm_g = p->clock[0].ppm;
    printf("seed 3: gripper %+.2f ppm, velocity boards %+.2f / %+.2f ppm, phases %.1f / %.1f us\n", ppm_g, ppm0,
           ppm1, p->velsense_phase_us[0], p->velsense_phase_us[1]);
    SG_CHECK(fabs(ppm_g) <= 100.0 && fabs(ppm0) <= 100.0 && fabs(ppm1) <= 100.0);
    SG_CHECK(ppm0 != ppm1 && p->velsense_phase_us[0] != p->velsense_phase_us[1]);
    const double t_add = (double)p->time_us;
    const uint64_t g0 = g_plant.board.time_us;
    run_and_record(&g_plant, 10.0);
    pt_true("windows of both boards recorded", g_n[0] > 1150 && g_n[1] > 1150, (double)g_n[0]);
    // each board's window period in plant time: 8333 µs of its own clock, 8333 / (1 + ppm·10⁻⁶)
    const uint32_t n = g_n[0] < g_n[1] ? g_n[0] : g_n[1];
    double a0, a1;
    const double s0 = fit(g_t[0], n, &a0), s1 = fit(g_t[1], n, &a1);
    // the window grids start at the seeded phases after the boards were added: the fitted first window is
    // late by the mean of the 50 µs recording chunk (25 µs) and early by a board's loop overshoot (a poll)
    pt_close("board 1's window grid at its phase, us", a0 - t_add, p->velsense_phase_us[0], 100.0);
    pt_close("board 2's window grid at its phase, us", a1 - t_add, p->velsense_phase_us[1], 100.0);
    pt_close("the two boards' windows out of phase by the seeded phase difference, us", a1 - a0,
             p->velsense_phase_us[1] - p->velsense_phase_us[0], 100.0);
    pt_close("board 1's window period on the plant clock, us", s0, 8333.0 / (1.0 + ppm0 * 1e-6), 0.05);
    pt_close("board 2's window period on the plant clock, us", s1, 8333.0 / (1.0 + ppm1 * 1e-6), 0.05);
    pt_close("the windows drift apart by the ppm difference, us per window", s1 - s0,
             8333.0 * (ppm0 - ppm1) * 1e-6, 0.05);
    // the gripper board's clock: (1 + ppm) × plant time, to within one firmware loop
    pt_close("gripper board time after 10 s of plant time, us", (double)(g_plant.board.time_us - g0),
             1.0e7 * (1.0 + ppm_g * 1e-6), 51.0);
    // the clocks come from the seed: the same seed, the same crystals
    const double keep[3] = {ppm_g, ppm0, ppm1};
    boot(3, 1);
    SG_CHECK(g_plant.clock[0].ppm == keep[0] && g_plant.clock[1].ppm == keep[1] && g_plant.clock[2].ppm == keep[2]);
    boot(4, 1);
    SG_CHECK(g_plant.clock[1].ppm != keep[1]);
}

static void test_clock_accumulator(void)
{
    // 10⁶ chunks of 7 µs at +37.5 ppm: exactly floor(7·10⁶ · 1.0000375) board µs, no drift from rounding
    sg_plant_clock_t c;
    memset(&c, 0, sizeof c);
    c.ppm = 37.5;
    uint64_t total = 0;
    for (int k = 0; k < 1000000; k++) { total += sg_plant_clock_advance(&c, 7u); }
    SG_CHECK(total == 7000262u);
}

static void test_in_phase_when_asked(void)
{
    boot(3, 0);
    const uint64_t g0 = g_plant.board.time_us, t0 = g_plant.time_us;
    run_and_record(&g_plant, 2.0);
    const uint32_t n = g_n[0] < g_n[1] ? g_n[0] : g_n[1];
    double worst = 0.0;
    for (uint32_t k = 0; k < n; k++) { worst = fmax(worst, fabs(g_t[1][k] - g_t[0][k])); }
    pt_true("independent_clocks 0: both boards' windows together", n > 200 && worst == 0.0, worst);
    pt_close("independent_clocks 0: the gripper board on the plant clock", (double)(g_plant.board.time_us - g0),
             (double)(g_plant.time_us - t0), 51.0);
}

int main(void)
{
    test_clock_accumulator();
    test_independent_clocks();
    test_in_phase_when_asked();
    return sg_test_finish();
}
