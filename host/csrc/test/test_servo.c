/// Host servo (host/csrc/servo.c): the supervisor's decisions on time-stamped inputs, RDT records from
/// hand-built bytes of the ATI manual's layout, the sequence accounting, and whole ticks: closed loop,
/// open loop on stale / never-seen / faulted boxes, no command while idle or with the link down, the re-arm
/// after a new link, f_d clamps and NaN requests, lossless rings that count what they cannot keep.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "servo.h"
#include "servo_fixture.h"
#include "sg_test.h"

static sg_supervisor_input_t fresh(uint64_t now)
{
    sg_supervisor_input_t in;
    memset(&in, 0, sizeof in);
    in.now_us = now;
    in.ft_arrival_us[0] = in.ft_arrival_us[1] = now - 1000u;
    in.ft_seen[0] = in.ft_seen[1] = 1;
    in.window_arrival_us[0] = in.window_arrival_us[1] = now - 8000u;
    in.window_seen[0] = in.window_seen[1] = 1;
    in.link_up = 1;
    in.mode = SG_SERVO_FORCE;
    in.f_d = 5.0f;
    in.f_d_last = 5.0f;
    return in;
}

static void test_supervisor(void)
{
    sg_supervisor_config_t cfg;
    sg_supervisor_default_config(&cfg);
    SG_CHECK(cfg.ft_max_age_us == 50000u && cfg.max_force == 45.0f && cfg.velocity_max_age_us == 100000u);
    sg_supervisor_output_t out;
    sg_supervisor_input_t in = fresh(1000000u);
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.flags == 0 && out.f_d == 5.0f);

    in = fresh(1000000u);  // box 2 exactly at the limit is fresh, 1 µs past it is stale
    in.ft_arrival_us[1] = 1000000u - 50000u;
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.flags == 0);
    in.ft_arrival_us[1] = 1000000u - 50001u;
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.flags == (SG_SUP_FT2_STALE | SG_SUP_OPEN_LOOP));

    in = fresh(1000000u);  // a box that never answered
    in.ft_seen[0] = 0;
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.flags == (SG_SUP_FT1_NEVER | SG_SUP_FT1_STALE | SG_SUP_OPEN_LOOP));

    in = fresh(1000000u);  // status words (manual, "System Status Code")
    in.ft_status[0] = 0x80020000u;  // saturation
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.flags == (SG_SUP_FT1_SATURATED | SG_SUP_OPEN_LOOP));
    in.ft_status[0] = 0x80010000u;  // only the latched monitor condition: a user threshold, data good
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.flags == 0);
    in.ft_status[1] = 0x90000000u;  // digital board error
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.flags == (SG_SUP_FT2_STATUS | SG_SUP_OPEN_LOOP));
    in.ft_status[1] = 0x80000000u;  // the summary bit alone
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.flags == (SG_SUP_FT2_STATUS | SG_SUP_OPEN_LOOP));

    in = fresh(1000000u);  // clamps and non-finite requests
    in.f_d = 50.0f;
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.f_d == 45.0f && out.flags == SG_SUP_FD_CLAMPED);
    in.f_d = -60.0f;
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.f_d == -45.0f && out.flags == SG_SUP_FD_CLAMPED);
    in.f_d = NAN;
    in.f_d_last = 7.5f;
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.f_d == 7.5f && out.flags == SG_SUP_FD_NONFINITE);
    in.f_d = INFINITY;
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.f_d == 7.5f && (out.flags & SG_SUP_FD_NONFINITE));

    in = fresh(1000000u);  // velocity windows: 100 ms old is fresh, older is stale, none is stale
    in.window_arrival_us[0] = 1000000u - 100000u;
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.flags == 0);
    in.window_arrival_us[0] = 1000000u - 100001u;
    in.window_seen[1] = 0;
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.flags == (SG_SUP_VEL1_STALE | SG_SUP_VEL2_STALE));  // the force loop is not affected

    in = fresh(1000000u);  // link down, idle
    in.link_up = 0;
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.flags == (SG_SUP_LINK_DOWN | SG_SUP_NO_COMMAND));
    in = fresh(1000000u);
    in.mode = SG_SERVO_IDLE;
    sg_supervisor_step(&cfg, &in, &out);
    SG_CHECK(out.flags == SG_SUP_NO_COMMAND);
}

/// One record exactly as the manual lays it out: big-endian u32 rdt_sequence, u32 ft_sequence, u32 status,
/// six i32 counts. Written byte by byte here, not with the servo's own encoder.
static void record(uint8_t out[36], uint32_t seq, uint32_t status, int32_t fz_counts)
{
    memset(out, 0, 36);
    out[0] = (uint8_t)(seq >> 24); out[1] = (uint8_t)(seq >> 16); out[2] = (uint8_t)(seq >> 8); out[3] = (uint8_t)seq;
    out[7] = 0x2A;  // ft_sequence 42
    out[8] = (uint8_t)(status >> 24); out[9] = (uint8_t)(status >> 16); out[10] = (uint8_t)(status >> 8);
    out[11] = (uint8_t)status;
    const uint32_t u = (uint32_t)fz_counts;  // Fz is the third count, bytes 20..23
    out[20] = (uint8_t)(u >> 24); out[21] = (uint8_t)(u >> 16); out[22] = (uint8_t)(u >> 8); out[23] = (uint8_t)u;
}

static void test_records_and_sequences(void)
{
    sg_servo_t *s = new_servo();
    static const uint8_t golden[36] = {  // rdt 1, ft 2, status 0, Fx 1e6 (1 N), Fz −5e6 (−5 N), Tz −1 count
        0x00, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x02, 0x00, 0x00, 0x00, 0x00,
        0x00, 0x0F, 0x42, 0x40, 0x00, 0x00, 0x00, 0x00, 0xFF, 0xB3, 0xB4, 0xC0,
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xFF, 0xFF, 0xFF, 0xFF};
    sg_servo_feed_ft(s, 0, golden, sizeof golden, 100u);
    sg_servo_snapshot_t snap;
    sg_servo_snapshot(s, &snap);
    SG_CHECK(snap.box[0].records == 1 && snap.ft_seen[0] == 1 && snap.ft_arrival_us[0] == 100u);
    SG_CHECK_NEAR(snap.ft[0][0], 1.0f, 1e-7f);
    SG_CHECK_NEAR(snap.ft[0][2], -5.0f, 1e-7f);
    SG_CHECK_NEAR(snap.ft[0][5], -1e-6f, 1e-12f);

    {  // each box decodes with its own counts per unit: box 1 set to lbf with 250000 counts per lbf has
       // 250000 / 4.4482216152605 = 56202.25 counts per N, so its −5·10⁶ counts are −88.96443 N; and in
       // lbf-in with 40000 counts per lbf-in, 40000 / 0.112984829 = 354030.0 counts per N·m, so its −1 count
       // of T_z is −2.824619e-6 N·m (box 0 keeps 10⁶ per N·m: −1e-6)
        sg_servo_t *t = calloc(1, sizeof *t);
        sg_servo_config_t cfg;
        sg_servo_default_config(&cfg);
        cfg.counts_per_force[1] = 56202.25f;
        cfg.counts_per_torque[1] = 0.0f;
        SG_CHECK(sg_servo_init(t, &cfg) == SG_ERR_RANGE);
        cfg.counts_per_torque[1] = NAN;
        SG_CHECK(sg_servo_init(t, &cfg) == SG_ERR_NONFINITE);
        cfg.counts_per_torque[1] = 354030.0f;
        SG_CHECK(sg_servo_init(t, &cfg) == SG_OK);
        sg_servo_feed_ft(t, 0, golden, sizeof golden, 100u);
        sg_servo_feed_ft(t, 1, golden, sizeof golden, 100u);
        sg_servo_snapshot_t two;
        sg_servo_snapshot(t, &two);
        SG_CHECK_NEAR(two.ft[0][2], -5.0f, 1e-7f);
        SG_CHECK_NEAR(two.ft[1][2], -88.96443f, 1e-4f);
        SG_CHECK_NEAR(two.ft[1][0], 17.79289f, 1e-4f);
        SG_CHECK_NEAR(two.ft[0][5], -1e-6f, 1e-12f);
        SG_CHECK_NEAR(two.ft[1][5], -2.824619e-6f, 1e-11f);
        free(t);
    }

    uint8_t dg[3 * 36];  // a buffered datagram of three records: 2, 3, 5 (4 lost)
    record(dg, 2, 0, 0);
    record(dg + 36, 3, 0, 0);
    record(dg + 72, 5, 0, -2000000);
    sg_servo_feed_ft(s, 0, dg, sizeof dg, 200u);
    sg_servo_snapshot(s, &snap);
    SG_CHECK(snap.box[0].records == 4 && snap.box[0].lost == 1 && snap.box[0].packets == 2);
    SG_CHECK_NEAR(snap.ft[0][2], -2.0f, 1e-7f);
    record(dg, 4, 0, -9000000);  // the late one fills the gap: out of order, not used
    sg_servo_feed_ft(s, 0, dg, 36, 300u);
    sg_servo_snapshot(s, &snap);
    SG_CHECK(snap.box[0].lost == 0 && snap.box[0].out_of_order == 1 && snap.box[0].records == 4);
    SG_CHECK_NEAR(snap.ft[0][2], -2.0f, 1e-7f);
    SG_CHECK(snap.ft_arrival_us[0] == 200u);  // a record not used does not refresh the age
    sg_servo_feed_ft(s, 0, dg, 36, 310u);    // the same again: duplicate
    record(dg, 5, 0, 0);
    sg_servo_feed_ft(s, 0, dg, 36, 320u);
    sg_servo_snapshot(s, &snap);
    SG_CHECK(snap.box[0].duplicates == 2 && snap.box[0].out_of_order == 1);
    sg_servo_feed_ft(s, 0, dg, 35, 330u);    // not a whole record
    sg_servo_feed_ft(s, 0, dg, 0, 330u);
    sg_servo_snapshot(s, &snap);
    SG_CHECK(snap.box[0].malformed == 2);
    record(dg, 1, 0x80020000u, 0);            // a new stream (restart at 1, far behind 5 + window? no: 4 behind)
    sg_servo_feed_ft(s, 0, dg, 36, 340u);
    sg_servo_snapshot(s, &snap);
    SG_CHECK(snap.box[0].duplicates == 3);    // 4 behind is within the window: a duplicate, not a restart
    record(dg, 5u + 2000u, 0, 0);
    sg_servo_feed_ft(s, 0, dg, 36, 350u);
    record(dg, 1, 0x80020000u, 0);            // 2004 behind: the box restarted its stream
    sg_servo_feed_ft(s, 0, dg, 36, 360u);
    sg_servo_snapshot(s, &snap);
    SG_CHECK(snap.box[0].restarts == 1 && snap.ft_status[0] == 0x80020000u && snap.box[0].status_errors == 1);
    record(dg, 0xFFFFFFFFu, 0, 0);            // wrap: 0xFFFFFFFF → 0 is one step ahead
    sg_servo_feed_ft(s, 1, dg, 36, 370u);
    record(dg, 0u, 0, 0);
    sg_servo_feed_ft(s, 1, dg, 36, 380u);
    sg_servo_snapshot(s, &snap);
    SG_CHECK(snap.box[1].records == 2 && snap.box[1].lost == 0);
    free(s);
}

static void feed_both(sg_servo_t *s, uint32_t seq, float f_n, uint64_t now)
{
    uint8_t rec[36];
    record(rec, seq, 0, (int32_t)lrintf(-f_n * 1e6f));
    sg_servo_feed_ft(s, 0, rec, 36, now);
    sg_servo_feed_ft(s, 1, rec, 36, now);
}

/// The command frame the servo queued last (decoded through core_c's codec), or NAN when none.
static float last_command(sg_servo_t *s, int *arms)
{
    uint8_t buf[4096];
    const size_t n = sg_servo_take_tx(s, SG_SERVO_GRIPPER, buf, sizeof buf);
    sg_proto_decoder_t dec;
    sg_proto_decoder_init(&dec);
    sg_proto_frame_t frame;
    float v = NAN;
    size_t pos = 0;
    *arms = 0;
    while (pos < n) {
        size_t used = 0;
        if (sg_proto_decoder_push(&dec, buf + pos, n - pos, &used, &frame) == SG_PROTO_FRAME) {
            if (frame.id == SG_MSG_GRIPPER_COMMAND) {
                sg_msg_gripper_command_t m;
                SG_CHECK(sg_proto_decode(&frame, &m, sizeof m) == SG_OK);
                v = m.voltage;
            } else if (frame.id == SG_MSG_GRIPPER_ARM) {
                (*arms)++;
            }
        }
        pos += used;
    }
    return v;
}

static void test_ticks(void)
{
    sg_servo_t *s = new_servo();
    int arms = 0;
    const float k_f = 3.9166f;
    uint64_t t = 1000000u;
    sg_servo_tick(s, t, t);  // idle: nothing is sent
    SG_CHECK(isnan(last_command(s, &arms)));
    SG_CHECK(sg_servo_set_target(s, 7, 1.0f) == SG_ERR_RANGE && sg_servo_set_target(s, 1, NAN) == SG_ERR_NONFINITE);
    SG_CHECK(sg_servo_set_target(s, SG_SERVO_FORCE, 5.0f) == SG_OK);
    // no box has answered yet: open loop, V = −f_d/k_f
    t += 2000u;
    sg_servo_tick(s, t, t);
    SG_CHECK_NEAR(last_command(s, &arms), -5.0f / k_f, 1e-5f);
    // both boxes read 0 N (not in contact): the PI's contact threshold keeps it open loop too
    uint32_t seq = 1;
    for (int i = 0; i < 10; i++) {
        t += 2000u;
        feed_both(s, seq++, 0.0f, t - 500u);
        sg_servo_tick(s, t, t);
    }
    SG_CHECK_NEAR(last_command(s, &arms), -5.0f / k_f, 1e-5f);
    // in contact at 4 N: f_c = f_d + (k_P/η) e + k_I I_c with e = 1 N and Δe = 1 − 5 N (the error before
    // contact was 5 N), so η = γ Δe² + 1 = 81 and I_c = min(e t_s, I_max/(η k_I)) = 10/8100 N·s
    t += 2000u;
    feed_both(s, seq++, 4.0f, t - 500u);
    sg_servo_tick(s, t, t);
    const float e = 1.0f, eta = 5.0f * 16.0f + 1.0f;
    const float f_c = 5.0f + 2.0f / eta * e + 100.0f * fminf(e * 0.002f, 10.0f / (eta * 100.0f));
    SG_CHECK_NEAR(last_command(s, &arms), -f_c / k_f, 1e-4f);
    // the boxes go silent: 50 ms later still closed loop, then open loop at the feed-forward voltage
    const uint64_t last_arrival = t - 500u;
    while (t + 2000u <= last_arrival + 50000u) {
        t += 2000u;
        sg_servo_tick(s, t, t);
    }
    sg_servo_snapshot_t snap;
    sg_servo_snapshot(s, &snap);
    SG_CHECK(!(snap.flags & SG_SUP_OPEN_LOOP));
    (void)last_command(s, &arms);
    t += 2000u;
    sg_servo_tick(s, t, t);
    sg_servo_snapshot(s, &snap);
    SG_CHECK(snap.flags & SG_SUP_FT1_STALE && snap.flags & SG_SUP_FT2_STALE && snap.flags & SG_SUP_OPEN_LOOP);
    SG_CHECK_NEAR(last_command(s, &arms), -5.0f / k_f, 1e-5f);
    // f_d beyond the limit: clamped to 45 N; V never beyond −20 V
    SG_CHECK(sg_servo_set_target(s, SG_SERVO_FORCE, 100.0f) == SG_OK);
    t += 2000u;
    sg_servo_tick(s, t, t);
    SG_CHECK_NEAR(last_command(s, &arms), -45.0f / k_f, 1e-4f);
    // link down: nothing is sent; back up: GRIPPER_ARM first, then the command
    sg_servo_set_link_failed(s, SG_SERVO_GRIPPER, 1);
    t += 2000u;
    sg_servo_tick(s, t, t);
    SG_CHECK(isnan(last_command(s, &arms)));
    sg_servo_snapshot(s, &snap);
    SG_CHECK(snap.flags & SG_SUP_LINK_DOWN && snap.link_failures[0] == 1);
    sg_servo_set_link_failed(s, SG_SERVO_GRIPPER, 0);
    t += 2000u;
    sg_servo_tick(s, t, t);
    SG_CHECK(!isnan(last_command(s, &arms)) && arms == 1);
    sg_servo_snapshot(s, &snap);
    SG_CHECK(snap.rearms == 1);
    // every tick is in the ring with its flags; the ring counts what it cannot keep
    sg_servo_tick_t ticks[64];
    uint32_t total = 0, got, open_loop = 0;
    while ((got = sg_servo_drain_ticks(s, ticks, 64)) > 0) {
        for (uint32_t i = 0; i < got; i++) { open_loop += (ticks[i].flags & SG_SUP_OPEN_LOOP) != 0; }
        total += got;
    }
    SG_CHECK(total == (uint32_t)snap.ticks && snap.tick_overflow == 0 && open_loop > 0);
    for (uint32_t i = 0; i < SG_SERVO_TICK_RING + 5u; i++) { sg_servo_tick(s, t, t); }
    sg_servo_snapshot(s, &snap);
    SG_CHECK(snap.tick_overflow == 5);
    free(s);
}

static void test_velocity_windows(void)
{
    sg_servo_t *s = new_servo();
    sg_msg_velsense_telemetry_t m;
    memset(&m, 0, sizeof m);
    uint8_t buf[SG_PROTO_MAX_ENCODED];
    size_t n = 0;
    for (uint32_t i = 0; i < SG_SERVO_WINDOW_RING + 3u; i++) {
        m.time_us = 8333u * i;
        m.dt = 0.008333f;
        m.v[0] = 0.01f * (float)i;
        m.used_mask = 7;
        m.counts[4] = (int16_t)(-100 - (int32_t)i);  // chip 3's x: a count the window record keeps per chip
        SG_CHECK(sg_proto_encode(SG_MSG_VELSENSE_TELEMETRY, (uint16_t)i, &m, buf, sizeof buf, &n) == SG_OK);
        sg_servo_feed_serial(s, SG_SERVO_VELSENSE2, buf, n, 5000u + i);
    }
    sg_servo_window_t w[8];
    SG_CHECK(sg_servo_drain_windows(s, 0, w, 8) == 0);
    SG_CHECK(sg_servo_drain_windows(s, 1, w, 8) == 8);
    SG_CHECK(w[3].time_us == 3u * 8333u && w[3].arrival_us == 5003u && w[3].used_mask == 7);
    SG_CHECK(w[3].counts[4] == -103 && w[3].counts[0] == 0 && w[3].counts[5] == 0);
    SG_CHECK_NEAR(w[3].v[0], 0.03f, 1e-7f);
    sg_servo_snapshot_t snap;
    sg_servo_snapshot(s, &snap);
    SG_CHECK(snap.windows[1] == SG_SERVO_WINDOW_RING + 3u && snap.window_overflow == 3);
    SG_CHECK(snap.window_arrival_us[1] == 5000u + SG_SERVO_WINDOW_RING + 2u);
    free(s);
}

/// Records whose status word (manual, "System Status Code") reports saturation (bit 17) or a fault are not
/// data: the newest usable wrench and its arrival stay, so the box goes stale 50 ms after its last usable
/// record; the latched monitor condition alone (0x80010000) is usable. Fz −5 N good, then −30 N in the bad
/// records (a saturated gauge's reading).
static void test_unusable_records(void)
{
    sg_servo_t *s = new_servo();
    uint8_t rec[36];
    record(rec, 1, 0, -5000000);
    sg_servo_feed_ft(s, 0, rec, 36, 1000u);
    sg_servo_feed_ft(s, 1, rec, 36, 1000u);
    static const uint32_t bad[] = {0x80020000u, 0x90000000u, 0x80000000u, 0x00000004u};
    for (uint32_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        record(rec, 2u + i, bad[i], -30000000);
        sg_servo_feed_ft(s, 0, rec, 36, 2000u + 1000u * i);
        sg_servo_snapshot_t snap;
        sg_servo_snapshot(s, &snap);
        SG_CHECK(snap.ft_status[0] == bad[i] && snap.box[0].records == 2u + i);
        SG_CHECK(snap.box[0].status_errors == 1u + i);
        SG_CHECK_NEAR(snap.ft[0][2], -5.0f, 1e-7f);  // still the usable −5 N
        SG_CHECK(snap.ft_arrival_us[0] == 1000u);
    }
    sg_servo_set_target(s, SG_SERVO_FORCE, 5.0f);
    sg_servo_tick(s, 6000u, 6000u);  // 5 ms after the last usable record: its age, the status flagged
    sg_servo_tick_t t;
    SG_CHECK(sg_servo_drain_ticks(s, &t, 1) == 1);
    SG_CHECK(t.flags & SG_SUP_FT1_STATUS && t.flags & SG_SUP_OPEN_LOOP && !(t.flags & SG_SUP_FT1_STALE));
    SG_CHECK_NEAR(t.ft_age[0], 0.005f, 1e-6f);
    SG_CHECK_NEAR(t.f_n, 5.0f, 1e-6f);
    sg_servo_tick(s, 51001u, 51001u);  // 50.001 ms after it: stale as well
    SG_CHECK(sg_servo_drain_ticks(s, &t, 1) == 1);
    SG_CHECK(t.flags & SG_SUP_FT1_STALE && t.flags & SG_SUP_FT1_STATUS);
    record(rec, 6, 0x80010000u, -7000000);  // the monitor latch alone: usable
    sg_servo_feed_ft(s, 0, rec, 36, 52000u);
    sg_servo_feed_ft(s, 1, rec, 36, 52000u);
    sg_servo_tick(s, 52500u, 52500u);
    SG_CHECK(sg_servo_drain_ticks(s, &t, 1) == 1);
    SG_CHECK(!(t.flags & (SG_SUP_FT1_STALE | SG_SUP_FT1_STATUS | SG_SUP_OPEN_LOOP)));
    SG_CHECK_NEAR(t.f_n, 7.0f, 1e-6f);

    sg_servo_t *never_good = new_servo();  // a box that answered with unusable records only
    record(rec, 1, 0x80020000u, -30000000);
    sg_servo_feed_ft(never_good, 0, rec, 36, 1000u);
    sg_servo_tick(never_good, 2000u, 2000u);
    SG_CHECK(sg_servo_drain_ticks(never_good, &t, 1) == 1);
    SG_CHECK(t.ft_age[0] == -1.0f && t.ft[0][2] == 0.0f && (t.flags & SG_SUP_FT1_SATURATED));
    free(never_good);
    free(s);
}

static void test_sine_reference(void)
{
    sg_servo_t *s = new_servo();
    const uint64_t t0 = 3000000u;
    SG_CHECK(sg_servo_set_sine(s, 5.0f, NAN, t0) == SG_ERR_NONFINITE);
    SG_CHECK(sg_servo_set_sine(s, -1.0f, 5.0f, t0) == SG_ERR_RANGE);
    SG_CHECK(sg_servo_set_sine(s, 5.0f, 250.0f, t0) == SG_ERR_RANGE);  // half of 500 Hz: not below Nyquist
    SG_CHECK(sg_servo_set_sine(s, 5.0f, 0.0f, t0) == SG_ERR_RANGE);
    SG_CHECK(sg_servo_set_target(s, SG_SERVO_FORCE, 15.0f) == SG_OK);
    SG_CHECK(sg_servo_set_sine(s, 5.0f, 5.0f, t0) == SG_OK);
    // 5 Hz: 200 ms per period, 100 ticks; each tick's f_d is 15 + 5·sin(2π·5·(deadline − t0)), by hand at the
    // quarters: 15, 20, 15, 10 N. A tick that runs 1.5 ms late keeps its deadline's value.
    const uint32_t quarter[4] = {0u, 25u, 50u, 75u};
    const float want[4] = {15.0f, 20.0f, 15.0f, 10.0f};
    sg_servo_tick_t tick[4];
    for (int q = 0; q < 4; q++) {
        const uint64_t deadline = t0 + 2000u * quarter[q];
        sg_servo_tick(s, deadline + (q == 1 ? 1500u : 0u), deadline);
        SG_CHECK(sg_servo_drain_ticks(s, &tick[q], 1) == 1);
        SG_CHECK_NEAR(tick[q].f_d, want[q], 1e-4f);
    }
    // a tenth of a period in: 15 + 5·sin(36°) = 17.939 N
    sg_servo_tick(s, t0 + 20000u, t0 + 20000u);
    SG_CHECK(sg_servo_drain_ticks(s, tick, 1) == 1);
    SG_CHECK_NEAR(tick[0].f_d, 17.93893f, 1e-4f);
    // a new target ends it (here the same mode and force): the reference is the plain f_d again
    SG_CHECK(sg_servo_set_target(s, SG_SERVO_FORCE, 15.0f) == SG_OK);
    sg_servo_tick(s, t0 + 50000u, t0 + 50000u);
    SG_CHECK(sg_servo_drain_ticks(s, tick, 1) == 1);
    SG_CHECK_NEAR(tick[0].f_d, 15.0f, 1e-6f);
    free(s);
}

int main(void)
{
    test_sine_reference();
    test_supervisor();
    test_records_and_sequences();
    test_unusable_records();
    test_ticks();
    test_velocity_windows();
    return sg_test_finish();
}
