/// Simulated Net F/T box (host/csrc/sim_netft.c) against the RDT specification (ATI 9620-05-NET FT, "UDP
/// Interface Using RDT"): request parsing from hand-built request bytes, record bytes hand-derived from the
/// big-endian layout, rdt_sequence restart and wrap, sample_count, software bias, the threshold latch,
/// status bits, buffered mode, takeover, pause without a burst, overrun resync, faults reproducible by
/// seed, and the crystal offset giving rate × (1 + ppm·10⁻⁶) over a long simulated time.
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "plant_test_util.h"
#include "sim_netft.h"

#define LOOPBACK 0x7F000001u
#define PORT_A 40000u
#define PORT_B 40001u

enum { CAPTURE = 4096 };

/// Datagrams a box sent: their bytes (the first 40 records' worth each), lengths and destinations.
typedef struct capture {
    uint32_t n;
    uint32_t len[CAPTURE];
    uint16_t port[CAPTURE];
    uint8_t data[CAPTURE][SG_SIM_NETFT_RECORD_BYTES];
    uint64_t hash;
} capture_t;

static capture_t g_cap;

static void sink(void *ctx, const uint8_t *data, size_t len, uint32_t addr, uint16_t port)
{
    capture_t *c = ctx;
    (void)addr;
    for (size_t i = 0; i < len; i++) { c->hash = (c->hash ^ data[i]) * 0x100000001B3ull; }  // FNV-1a
    if (c->n < CAPTURE) {
        c->len[c->n] = (uint32_t)len;
        c->port[c->n] = port;
        memcpy(c->data[c->n], data, len < SG_SIM_NETFT_RECORD_BYTES ? len : SG_SIM_NETFT_RECORD_BYTES);
    }
    c->n++;
}

/// A box powered up at t = 0 with no crystal offset and no phase, sending into g_cap.
static void fresh_box(sg_sim_netft_t *box, sg_sim_netft_config_t *cfg)
{
    memset(&g_cap, 0, sizeof g_cap);
    g_cap.hash = 0xCBF29CE484222325ull;
    SG_CHECK(sg_sim_netft_init(box, cfg, 0) == 0);
    box->send = sink;
    box->send_ctx = &g_cap;
}

static void plain_config(sg_sim_netft_config_t *cfg)
{
    sg_sim_netft_default_config(cfg, 1);
    cfg->ppm = 0.0;
    cfg->phase_us = 0.0;
}

// the spec's request: uint16 0x1234, uint16 command, uint32 sample_count, big-endian
static const uint8_t START_RT_10[8] = {0x12, 0x34, 0x00, 0x02, 0x00, 0x00, 0x00, 0x0A};
static const uint8_t START_RT[8] = {0x12, 0x34, 0x00, 0x02, 0x00, 0x00, 0x00, 0x00};
static const uint8_t START_BUF[8] = {0x12, 0x34, 0x00, 0x03, 0x00, 0x00, 0x00, 0x00};
static const uint8_t START_MULTI[8] = {0x12, 0x34, 0x00, 0x04, 0x00, 0x00, 0x00, 0x00};
static const uint8_t STOP[8] = {0x12, 0x34, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
static const uint8_t RESET_LATCH[8] = {0x12, 0x34, 0x00, 0x41, 0x00, 0x00, 0x00, 0x00};
static const uint8_t SET_BIAS[8] = {0x12, 0x34, 0x00, 0x42, 0x00, 0x00, 0x00, 0x00};

static void run(sg_sim_netft_t *box, uint64_t from_us, uint64_t to_us, uint64_t step_us, const double *w)
{
    for (uint64_t t = from_us; t <= to_us; t += step_us) { (void)sg_sim_netft_service(box, t, w); }
}

static uint32_t be32(const uint8_t *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | p[3];
}

static void test_defaults_and_requests(void)
{
    sg_sim_netft_config_t cfg;
    sg_sim_netft_default_config(&cfg, 7);
    SG_CHECK(cfg.rate_hz == 1000.0 && cfg.counts_per_force == 1.0e6 && cfg.counts_per_torque == 1.0e6);
    SG_CHECK(cfg.first_rdt_sequence == 1u && cfg.records_per_packet == 1u && cfg.internal_rate_hz == 7000.0);
    pt_true("seeded crystal offset within ±100 ppm", fabs(cfg.ppm) <= 100.0, cfg.ppm);
    pt_true("seeded start phase within one period", cfg.phase_us >= 0.0 && cfg.phase_us < 1000.0, cfg.phase_us);
    sg_sim_netft_config_t other;
    sg_sim_netft_default_config(&other, 8);
    SG_CHECK(other.ppm != cfg.ppm && other.phase_us != cfg.phase_us);

    sg_sim_netft_t box;
    plain_config(&cfg);
    fresh_box(&box, &cfg);
    const uint8_t short_req[7] = {0x12, 0x34, 0x00, 0x02, 0x00, 0x00, 0x00};
    const uint8_t bad_header[8] = {0x12, 0x35, 0x00, 0x02, 0x00, 0x00, 0x00, 0x00};
    const uint8_t unknown[8] = {0x12, 0x34, 0x00, 0x99, 0x00, 0x00, 0x00, 0x00};
    SG_CHECK(sg_sim_netft_request(&box, short_req, 7, LOOPBACK, PORT_A, 100, NULL) == -1);
    SG_CHECK(sg_sim_netft_request(&box, bad_header, 8, LOOPBACK, PORT_A, 100, NULL) == -1);
    SG_CHECK(sg_sim_netft_request(&box, START_RT, 8, 0x0A000001u, PORT_A, 100, NULL) == -2);  // 10.0.0.1
    SG_CHECK(box.stats.bad_requests == 2 && box.stats.requests == 0 && !box.streaming);
    SG_CHECK(sg_sim_netft_request(&box, unknown, 8, LOOPBACK, PORT_A, 100, NULL) == 0x99);
    SG_CHECK(!box.streaming && box.stats.requests == 1);
    SG_CHECK(sg_sim_netft_next_due(&box) == UINT64_MAX);
    SG_CHECK(sg_sim_netft_request(&box, START_RT_10, 8, LOOPBACK, PORT_A, 100, NULL) == 0x0002);
    SG_CHECK(box.streaming && box.counted && box.remaining == 10u && box.stats.new_clients == 1);
    SG_CHECK(sg_sim_netft_next_due(&box) == 1000u);  // the box's next tick after the request
    SG_CHECK(sg_sim_netft_request(&box, START_MULTI, 8, LOOPBACK, PORT_A, 200, NULL) == 0x0004);
    SG_CHECK(box.streaming && !box.counted && box.stats.takeovers == 0 && box.stats.new_clients == 1);
    SG_CHECK(sg_sim_netft_request(&box, STOP, 8, LOOPBACK, PORT_A, 300, NULL) == 0x0000 && !box.streaming);
}

static void test_record_bytes(void)
{
    sg_sim_netft_config_t cfg;
    plain_config(&cfg);
    cfg.counts_per_torque = 1.0;  // torques of 1.5, 2.5, −0.5 counts: exact halves, rounded to even
    sg_sim_netft_t box;
    fresh_box(&box, &cfg);
    (void)sg_sim_netft_request(&box, START_RT, 8, LOOPBACK, PORT_A, 500, NULL);
    const double w[6] = {1.0, 1.0e4, -2.5, 1.5, 2.5, -0.5};
    SG_CHECK(sg_sim_netft_service(&box, 999, w) == 0);
    SG_CHECK(sg_sim_netft_service(&box, 1000, w) == 1);
    // rdt_sequence 1, ft_sequence 7 (1 ms at 7 kHz), status 0, Fx 10⁶ = 0x000F4240, Fy 10¹⁰ saturated
    // 0x7FFFFFFF, Fz −2.5·10⁶ = 0xFFD9DA60, Tx 1.5 → 2, Ty 2.5 → 2, Tz −0.5 → 0
    const uint8_t want[36] = {0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x07, 0x00, 0x00, 0x00, 0x00,
                              0x00, 0x0F, 0x42, 0x40, 0x7F, 0xFF, 0xFF, 0xFF, 0xFF, 0xD9, 0xDA, 0x60,
                              0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0x00};
    SG_CHECK(g_cap.n == 1 && g_cap.len[0] == 36 && g_cap.port[0] == PORT_A);
    SG_CHECK(memcmp(g_cap.data[0], want, 36) == 0);
    // NaN → 0, −10¹⁰ saturated to 0x80000000, −1.5 → −2 = 0xFFFFFFFE
    const double w2[6] = {NAN, -1.0e4, 0.0, -1.5, 0.0, 0.0};
    SG_CHECK(sg_sim_netft_service(&box, 2000, w2) == 1);
    const uint8_t want2[36] = {0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0x0E, 0x00, 0x00, 0x00, 0x00,
                               0x00, 0x00, 0x00, 0x00, 0x80, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,
                               0xFF, 0xFF, 0xFF, 0xFE, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
    SG_CHECK(g_cap.n == 2 && memcmp(g_cap.data[1], want2, 36) == 0);
    int32_t counts[6];
    sg_sim_netft_counts(&box, w, counts);
    SG_CHECK(counts[0] == 1000000 && counts[1] == INT32_MAX && counts[2] == -2500000 && counts[3] == 2 &&
             counts[4] == 2 && counts[5] == 0);
}

static void test_sequence_count_bias_status(void)
{
    sg_sim_netft_config_t cfg;
    plain_config(&cfg);
    sg_sim_netft_t box;
    fresh_box(&box, &cfg);
    double w[6] = {0.0, 0.0, -2.5, 0.0, 0.0, 0.0};
    (void)sg_sim_netft_request(&box, START_RT, 8, LOOPBACK, PORT_A, 0, w);
    run(&box, 0, 5000, 100, w);  // records at 0, 1, ..., 5 ms
    SG_CHECK(g_cap.n == 6 && be32(g_cap.data[5]) == 6u);
    (void)sg_sim_netft_request(&box, START_RT, 8, LOOPBACK, PORT_A, 5500, w);  // restart: sequence from 1
    run(&box, 5600, 6000, 100, w);
    SG_CHECK(g_cap.n == 7 && be32(g_cap.data[6]) == 1u);
    // bias: later readings minus the reading at the command
    (void)sg_sim_netft_request(&box, SET_BIAS, 8, LOOPBACK, PORT_A, 6100, w);
    w[2] = -3.5;
    run(&box, 6200, 7000, 100, w);
    SG_CHECK(g_cap.n == 8 && be32(g_cap.data[7] + 20) == 0xFFF0BDC0u);  // −10⁶
    // status bits OR'd in, the monitor latch held until 0x0041
    box.faults.status_bits = 0x4u;
    sg_sim_netft_trip_monitor(&box);
    run(&box, 7100, 8000, 100, w);
    SG_CHECK(g_cap.n == 9 && be32(g_cap.data[8] + 8) == 0x80010004u);
    (void)sg_sim_netft_request(&box, RESET_LATCH, 8, LOOPBACK, PORT_A, 8100, w);
    run(&box, 8200, 9000, 100, w);
    SG_CHECK(g_cap.n == 10 && be32(g_cap.data[9] + 8) == 0x4u);
    // sample_count 10: exactly ten records, then the stream ends by itself
    (void)sg_sim_netft_request(&box, START_RT_10, 8, LOOPBACK, PORT_A, 9100, w);
    run(&box, 9200, 40000, 100, w);
    SG_CHECK(g_cap.n == 20 && !box.streaming && be32(g_cap.data[19]) == 10u);
    // wrap of rdt_sequence
    cfg.first_rdt_sequence = 0xFFFFFFFEu;
    fresh_box(&box, &cfg);
    (void)sg_sim_netft_request(&box, START_RT, 8, LOOPBACK, PORT_A, 0, w);
    run(&box, 0, 3000, 100, w);
    SG_CHECK(g_cap.n == 4 && be32(g_cap.data[0]) == 0xFFFFFFFEu && be32(g_cap.data[1]) == 0xFFFFFFFFu &&
             be32(g_cap.data[2]) == 0u && be32(g_cap.data[3]) == 1u);
}

static void test_buffered_takeover_pause_overrun(void)
{
    sg_sim_netft_config_t cfg;
    plain_config(&cfg);
    cfg.records_per_packet = 10u;
    sg_sim_netft_t box;
    fresh_box(&box, &cfg);
    (void)sg_sim_netft_request(&box, START_BUF, 8, LOOPBACK, PORT_A, 0, NULL);
    run(&box, 0, 19500, 100, NULL);
    SG_CHECK(g_cap.n == 2 && g_cap.len[0] == 360u && g_cap.len[1] == 360u && box.stats.records_sent == 20u);
    // a start from another address takes the stream over
    (void)sg_sim_netft_request(&box, START_RT, 8, LOOPBACK, PORT_B, 20000, NULL);
    run(&box, 20000, 22000, 100, NULL);
    SG_CHECK(box.stats.takeovers == 1u && box.stats.new_clients == 2u && g_cap.port[g_cap.n - 1] == PORT_B);
    SG_CHECK(g_cap.len[g_cap.n - 1] == 36u && be32(g_cap.data[g_cap.n - 1]) == 3u);
    // paused: nothing, the sequence holds; resumed: one record at the next tick, no burst
    const uint32_t before = g_cap.n;
    box.faults.paused = 1;
    run(&box, 22100, 60000, 100, NULL);
    SG_CHECK(g_cap.n == before && sg_sim_netft_next_due(&box) == UINT64_MAX);
    box.faults.paused = 0;
    run(&box, 60100, 60100, 100, NULL);
    run(&box, 61000, 61000, 100, NULL);
    SG_CHECK(g_cap.n == before + 1u && be32(g_cap.data[before]) == 4u);
    // a 60 ms gap in service (> max_lag 50 ms): resync and count an overrun, no burst
    run(&box, 121000, 121000, 100, NULL);
    SG_CHECK(box.stats.overruns == 1u && g_cap.n == before + 2u);
    // a 20 ms gap (< max_lag): the 20 missed records (122..141 ms) go out, the oldest 19 ms late
    run(&box, 141000, 141000, 100, NULL);
    SG_CHECK(g_cap.n == before + 22u && box.stats.max_lateness_us == 19000u);
}

static uint64_t faulted_run(uint64_t seed, sg_sim_netft_stats_t *st)
{
    sg_sim_netft_config_t cfg;
    plain_config(&cfg);
    cfg.seed = seed;
    sg_sim_netft_t box;
    fresh_box(&box, &cfg);
    box.faults.drop_rate = 0.2;
    box.faults.reorder_rate = 0.1;
    box.faults.duplicate_rate = 0.1;
    (void)sg_sim_netft_request(&box, START_RT, 8, LOOPBACK, PORT_A, 0, NULL);
    run(&box, 0, 1999000, 1000, NULL);
    *st = box.stats;
    return g_cap.hash;
}

static void test_faults_by_seed(void)
{
    sg_sim_netft_stats_t a, b, c;
    const uint64_t ha = faulted_run(5, &a), hb = faulted_run(5, &b), hc = faulted_run(6, &c);
    SG_CHECK(ha == hb && a.dropped == b.dropped && a.reordered == b.reordered && a.duplicated == b.duplicated);
    SG_CHECK(ha != hc);
    SG_CHECK(a.records_sent == 2000u);
    // 2000 datagrams: 20 % dropped, of the rest ~10 % held (one at a time) and 10 % duplicated (3 σ bounds)
    pt_true("drop_rate 0.2 of 2000", a.dropped >= 345 && a.dropped <= 455, (double)a.dropped);
    pt_true("duplicate_rate 0.1", a.duplicated >= 120 && a.duplicated <= 200, (double)a.duplicated);
    pt_true("reorder_rate 0.1", a.reordered >= 110 && a.reordered <= 200, (double)a.reordered);
    SG_CHECK(a.packets_sent == a.records_sent - a.dropped + a.duplicated);
}

static void test_crystal_rate(void)
{
    // 100 s of host time: a +100 ppm box sends 100 010 records, a −100 ppm box 99 990 (±1 for the ends)
    const double ppm[2] = {100.0, -100.0};
    for (int k = 0; k < 2; k++) {
        sg_sim_netft_config_t cfg;
        plain_config(&cfg);
        cfg.ppm = ppm[k];
        cfg.phase_us = 250.0;
        sg_sim_netft_t box;
        fresh_box(&box, &cfg);
        (void)sg_sim_netft_request(&box, START_RT, 8, LOOPBACK, PORT_A, 0, NULL);
        SG_CHECK(sg_sim_netft_next_due(&box) == 250u);  // the first tick at the start phase
        run(&box, 0, 100000000u - 1u, 50, NULL);
        const double want = 100.0 * 1000.0 * (1.0 + ppm[k] * 1e-6);
        pt_close(k == 0 ? "records in 100 s at +100 ppm" : "records in 100 s at -100 ppm",
                 (double)box.stats.records_sent, want, 1.0);
        pt_true("lateness against the grid within one service step", box.stats.max_lateness_us < 50u,
                (double)box.stats.max_lateness_us);
        // ft_sequence runs at 7 kHz on the same crystal: 700 070 / 699 930 counts in 100 s
        pt_close("ft_sequence after 100 s", (double)sg_sim_netft_ft_sequence(&box, 100000000u),
                 700000.0 * (1.0 + ppm[k] * 1e-6), 1.0);
    }
}

int main(void)
{
    test_defaults_and_requests();
    test_record_bytes();
    test_sequence_count_bias_status();
    test_buffered_takeover_pause_overrun();
    test_faults_by_seed();
    test_crystal_rate();
    return sg_test_finish();
}
