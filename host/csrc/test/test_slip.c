/// The slip controllers (host/csrc/slip.c) on hand-worked steps, and the servo's slip law (sg_servo_set_law):
/// one step per pair of windows whatever order the boards send them in, with the mean dt; one finger goes on
/// only in a hold; fallbacks to a hold on no F/T, a silent board and an invalid window; a finished slide
/// holds at its last force; nothing reaches f_d while the mode is not FORCE.
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "servo.h"
#include "servo_fixture.h"
#include "sg_test.h"

static const sg_contact_t CONTACT = {0.5, 0.005};

static void test_trapezoid(void)
{
    // 20 mm in 2 s, a quarter accelerating: v_max = 0.02/(2 · 0.75) = 13.333 mm/s, a = v_max/0.5 s
    const sg_trapezoid_t tr = {0.02, 2.0, 0.25};
    double o[3];
    sg_trapezoid_at(&tr, 0.25, o);  // ½ a t² = ½ · 0.026667 · 0.0625
    SG_CHECK(fabs(o[0] - 0.000833333) < 1e-9 && fabs(o[1] - 0.00666667) < 1e-8 && fabs(o[2] - 0.0266667) < 1e-7);
    sg_trapezoid_at(&tr, 1.0, o);   // ramp 3.333 mm + cruise 0.5 s · 13.333 mm/s
    SG_CHECK(fabs(o[0] - 0.01) < 1e-12 && fabs(o[1] - 0.0133333) < 1e-7 && o[2] == 0.0);
    sg_trapezoid_at(&tr, 1.75, o);  // mirror of t = 0.25
    SG_CHECK(fabs(o[0] - 0.0191667) < 1e-7 && fabs(o[1] - 0.00666667) < 1e-8 && fabs(o[2] + 0.0266667) < 1e-7);
    sg_trapezoid_at(&tr, 3.0, o);
    SG_CHECK(o[0] == 0.02 && o[1] == 0.0);
}

static sg_avoid_config_t avoid_config(void)
{
    return (sg_avoid_config_t){2.0, 100.0, 2.0, 0.95, 1e-5, 45.0};
}

static void test_steps(void)
{
    sg_avoid_t a;
    const sg_avoid_config_t acfg = avoid_config();
    sg_avoid_init(&a, &acfg, CONTACT, NAN);
    SG_CHECK(a.f_d == 4.0);  // γ_s · f_n,s,min
    const double load[3] = {3.0, 0.0, 0.0}, still[3] = {0.0, 0.0, 0.0}, slip[3] = {0.05, 0.0, 0.0};
    SG_CHECK(fabs(sg_avoid_step(&a, load, still) - 12.0) < 1e-4);  // 2 · 3 N / 0.5, up at once
    SG_CHECK(fabs(sg_avoid_step(&a, still, still) - (0.95 * 12.0 + 0.05 * 4.0)) < 1e-4);  // decays
    SG_CHECK(fabs(sg_avoid_demand(&a, still, slip) - (4.0 + 100.0 * 0.05)) < 1e-9);
    const double nan3[3] = {NAN, 0.0, 0.0};
    const double before = a.f_d;
    SG_CHECK(sg_avoid_step(&a, nan3, still) == before);  // a non-finite input changes nothing

    // one linear-slip step worked by hand: 20 mm in 2 s, f_start 4 N, f̄ = (1, 0, 0) N, v̄ = (10 mm/s, 0, 0),
    // dt 10 ms. p = 0.1 mm; p_d = ½ a t² = 1.3333 µm, v_d = a t = 0.26667 mm/s; v_c = v_d + 2 (p_d − p) =
    // 0.069333 mm/s; dv/dt = 1 m/s² ≥ 0.1: f_s stays 4 N; e = v_c − v̄_t = −9.930667 mm/s; ∫e = −99.30667 µm;
    // f = 4 − 50 · 4 · e − 1000 ∫e + 0.1 · 4 · 1 = 4 + 1.9861333 + 0.0993067 + 0.4 = 6.48544 N
    const sg_linear_slip_config_t lcfg = {2.0, 50.0, 1000.0, 0.1, 0.95, 0.9, 20.0, 1e-3, 2e-3, 0.1, 45.0};
    sg_linear_slip_t l;
    sg_linear_slip_init(&l, &lcfg, CONTACT, 0.02, 2.0, 4.0);
    const double f1[3] = {1.0, 0.0, 0.0}, v1[3] = {0.01, 0.0, 0.0};
    SG_CHECK(fabs(sg_linear_slip_step(&l, f1, v1, 0.01) - 6.48544) < 1e-5);
    SG_CHECK(fabs(l.p - 1e-4) < 1e-15 && l.f_s == 4.0 && !l.done);
    SG_CHECK(sg_linear_slip_step(&l, f1, v1, 0.0) == l.f_d);  // dt ≤ 0: no step
    SG_CHECK(fabs(l.t - 0.01) < 1e-15);
    // at 19 mm of 20 (tolerance 1 mm) it is done
    const double fast[3] = {0.02, 0.0, 0.0};
    for (int i = 0; i < 94; i++) { (void)sg_linear_slip_step(&l, f1, fast, 0.01); }
    SG_CHECK(!l.done && l.p < 0.019);
    (void)sg_linear_slip_step(&l, f1, fast, 0.01);  // p = 0.1 + 95 · 0.2 = 19.1 mm
    SG_CHECK(l.done);

    // rotational: 30° in 3 s; the first step holds the tangential load it starts against, so f_d ≥ f̄_t/μ̄_c
    const sg_rotational_slip_config_t rcfg = {2.0, 2.0, 40.0, 0.05, 0.95, 0.9, 1e-5, 20.0, 0.017453292519943295,
                                              0.02, 0.1, 10.0, 0.75, 45.0, 1};
    sg_rotational_slip_t r;
    sg_rotational_slip_init(&r, &rcfg, CONTACT, 0.5235987755982988, 3.0, 3.0);
    const double held[3] = {2.0, 0.0, 0.0};
    SG_CHECK(sg_rotational_slip_step(&r, held, still, 0.01) >= 4.0 - 1e-12 && r.f_t_hold == 2.0);
    const double light[3] = {0.1, 0.0, 0.0};
    SG_CHECK(sg_rotational_slip_step(&r, light, still, 0.01) >= 4.0 - 1e-12);  // still 2 N / 0.5
    // θ is the net turn: 10 ms at −0.2 rad/s, then a rock back at +0.05 rad/s: 2 − 0.5 = 1.5 mrad (∫|ω̄| would
    // say 2.5)
    const double turning[3] = {0.0, 0.0, -0.2}, rocking[3] = {0.0, 0.0, 0.05};
    (void)sg_rotational_slip_step(&r, held, turning, 0.01);
    (void)sg_rotational_slip_step(&r, held, rocking, 0.01);
    SG_CHECK(fabs(r.theta - 0.0015) < 1e-15 && fabs(r.turn + 0.0015) < 1e-15);
    sg_rotational_slip_config_t paper = rcfg;  // the paper's ∫|ω̄| dt counts the rock back as turning
    paper.net_turn = 0;
    sg_rotational_slip_init(&r, &paper, CONTACT, 0.5235987755982988, 3.0, 3.0);
    (void)sg_rotational_slip_step(&r, held, turning, 0.01);
    (void)sg_rotational_slip_step(&r, held, rocking, 0.01);
    SG_CHECK(fabs(r.theta - 0.0025) < 1e-15);

    // hinge: γ_h f̄_t/μ̄_c + k_P,h v̄_t = 1.4 · 1 / 0.5 + 100 · 0.01 = 3.8 N, up at once, max_force clamps
    const sg_hinge_config_t hcfg = {1.4, 100.0, 0.9, 0.95, 45.0};
    sg_hinge_t h;
    sg_hinge_init(&h, &hcfg, CONTACT, 0.0);
    SG_CHECK(fabs(sg_hinge_step(&h, f1, v1) - 3.8) < 1e-12);
    const double huge[3] = {100.0, 0.0, 0.0};
    SG_CHECK(sg_hinge_step(&h, huge, still) == 45.0);
}

/// A record of both boxes with F_x = fx N (box 2 mirrored: the same load in {M}), 10⁶ counts per N.
static void feed_ft(sg_servo_t *s, uint32_t seq, double fx, uint64_t now)
{
    uint8_t rec[36];
    memset(rec, 0, sizeof rec);
    rec[0] = (uint8_t)(seq >> 24); rec[1] = (uint8_t)(seq >> 16); rec[2] = (uint8_t)(seq >> 8); rec[3] = (uint8_t)seq;
    const uint32_t u = (uint32_t)(int32_t)lrint(fx * 1e6);  // F_x, the first count, bytes 12..15
    rec[12] = (uint8_t)(u >> 24); rec[13] = (uint8_t)(u >> 16); rec[14] = (uint8_t)(u >> 8); rec[15] = (uint8_t)u;
    sg_servo_feed_ft(s, 0, rec, 36, now);
    sg_servo_feed_ft(s, 1, rec, 36, now);
}

/// A window of finger k (0, 1) with v_x = vx m/s over dt s, at `now`; used_mask 0 means no estimate.
static void feed_window(sg_servo_t *s, uint32_t k, float vx, float dt, uint8_t used_mask, uint64_t now)
{
    sg_msg_velsense_telemetry_t m;
    memset(&m, 0, sizeof m);
    m.dt = dt;
    m.v[0] = vx;
    m.used_mask = used_mask;
    m.valid_mask = 7;
    uint8_t buf[SG_PROTO_MAX_ENCODED];
    size_t n = 0;
    SG_CHECK(sg_proto_encode(SG_MSG_VELSENSE_TELEMETRY, 1, &m, buf, sizeof buf, &n) == SG_OK);
    sg_servo_feed_serial(s, SG_SERVO_VELSENSE1 + k, buf, n, now);
}

/// A servo in FORCE at 3 N whose boards and boxes have been heard from at t = 1000 µs (F/T only when `ft`),
/// with one tick run: no flag is stale yet.
static sg_servo_t *primed(int ft)
{
    sg_servo_t *s = new_servo();
    SG_CHECK(sg_servo_set_target(s, SG_SERVO_FORCE, 3.0f) == SG_OK);
    if (ft) { feed_ft(s, 1, 1.0, 1000); }
    feed_window(s, 0, 0.0f, 0.008333f, 7, 1000);
    feed_window(s, 1, 0.0f, 0.008333f, 7, 1000);
    sg_servo_tick(s, 1000, 1000);
    return s;
}

static sg_slip_law_t law_of(uint8_t kind)
{
    sg_slip_law_t law;
    memset(&law, 0, sizeof law);
    law.kind = kind;
    const sg_avoid_config_t acfg = avoid_config();
    sg_avoid_init(&law.hold, &acfg, CONTACT, 5.0);
    law.f_min = 1.0;
    const sg_linear_slip_config_t lcfg = {2.0, 50.0, 1000.0, 0.1, 0.95, 0.9, 20.0, 1e-3, 2e-3, 0.1, 45.0};
    sg_linear_slip_init(&law.linear, &lcfg, CONTACT, 0.02, 2.0, 4.0);
    return law;
}

static void test_law_pairs(void)
{
    sg_servo_t *s = primed(1);
    sg_slip_law_t law = law_of(SG_SLIP_LINEAR);
    sg_servo_law_t out;
    law.kind = 9;
    SG_CHECK(sg_servo_set_law(s, &law) == SG_ERR_RANGE);
    law.kind = SG_SLIP_LINEAR;
    SG_CHECK(sg_servo_set_law(s, &law) == SG_OK);
    SG_CHECK(s->f_d_request == 4.0f);  // the slide's start force, at once
    uint64_t t = 1000;
    // finger 1 twice (its board is ahead), then finger 2: one step, on finger 1's two windows, dt the mean of
    // the fingers' 16.7 and 8.3 ms
    feed_window(s, 0, 0.010f, 0.008333f, 7, t += 1000);
    feed_window(s, 0, 0.030f, 0.008333f, 7, t += 8333);
    sg_servo_get_law(s, &out);
    SG_CHECK(out.steps == 0 && out.pending[0] == 2);
    feed_window(s, 1, 0.020f, 0.008333f, 7, t += 1000);
    sg_servo_get_law(s, &out);
    SG_CHECK(out.steps == 1 && out.pairs == 1 && out.law.kind == SG_SLIP_LINEAR);
    SG_CHECK(fabs(out.law.linear.t - 0.5 * (2 * 0.008333 + 0.008333)) < 1e-6);
    // v̄_x = ½ (20 mm/s + 20 mm/s): finger 1's dt-weighted mean of 10 and 30 is 20 mm/s, finger 2 sent 20
    SG_CHECK(fabs(out.law.linear.p - 0.020 * out.law.linear.t) < 1e-8);
    SG_CHECK(s->f_d_request == (float)out.law.linear.f_d);  // its force is the request before the next tick
    // while not in FORCE mode nothing of the law reaches f_d
    SG_CHECK(sg_servo_set_target(s, SG_SERVO_IDLE, 0.0f) == SG_OK);
    feed_window(s, 0, 0.010f, 0.008333f, 7, t += 1000);
    feed_window(s, 1, 0.010f, 0.008333f, 7, t += 1000);
    sg_servo_get_law(s, &out);
    SG_CHECK(out.steps == 2 && s->f_d_request == 0.0f);
    free(s);
}

static void test_law_fallbacks(void)
{
    // no F/T ever: the next tick's OPEN_LOOP turns a slide into a hold at max(f_d, f_min)
    sg_servo_t *s = primed(0);
    sg_slip_law_t law = law_of(SG_SLIP_LINEAR);
    sg_servo_law_t out;
    SG_CHECK(sg_servo_set_law(s, &law) == SG_OK);
    sg_servo_tick(s, 3000, 3000);
    sg_servo_get_law(s, &out);
    SG_CHECK(out.law.kind == SG_SLIP_HOLD && out.event == SG_LAW_EVENT_FT_STALE && out.events == 1);
    SG_CHECK(out.event_from == SG_SLIP_LINEAR && (out.event_flags & SG_SUP_FT1_NEVER));
    SG_CHECK(out.event_f_d == 4.0 && s->f_d_request == 4.0f && out.event_us == 3000u);
    free(s);

    // finger 2's board silent for more than 100 ms while finger 1's windows come: a hold, naming finger 2
    s = primed(1);
    law = law_of(SG_SLIP_LINEAR);
    SG_CHECK(sg_servo_set_law(s, &law) == SG_OK);
    uint64_t t = 1000;
    uint32_t seq = 2;
    for (int i = 0; i < 60; i++) {  // 120 ms of 2 ms ticks, F/T fresh, finger 1 every 8 ms
        t += 2000;
        feed_ft(s, seq++, 1.0, t);
        if (i % 4 == 0) { feed_window(s, 0, 0.0f, 0.008333f, 7, t); }
        sg_servo_tick(s, t, t);
    }
    sg_servo_get_law(s, &out);
    SG_CHECK(out.law.kind == SG_SLIP_HOLD && out.event == SG_LAW_EVENT_VEL_STALE && out.event_finger == 2u);
    // the hold goes on with finger 1 alone: its windows keep stepping it
    const uint64_t steps = out.steps, pairs = out.pairs;
    for (int i = 0; i < 8; i++) {
        t += 2000;
        feed_ft(s, seq++, 1.0, t);
        if (i % 4 == 0) { feed_window(s, 0, 0.0f, 0.008333f, 7, t); }
        sg_servo_tick(s, t, t);
    }
    sg_servo_get_law(s, &out);
    SG_CHECK(out.steps == steps + 2 && out.pairs == pairs);
    free(s);

    // a window that used fewer than two chips: a hold
    s = primed(1);
    law = law_of(SG_SLIP_LINEAR);
    SG_CHECK(sg_servo_set_law(s, &law) == SG_OK);
    t = 1000;
    feed_window(s, 0, 0.0f, 0.008333f, 0, t += 1000);
    sg_servo_get_law(s, &out);
    SG_CHECK(out.law.kind == SG_SLIP_HOLD && out.event == SG_LAW_EVENT_VEL_INVALID && out.event_finger == 1u);
    free(s);

    // a slide that reaches its target holds from its last force
    s = primed(1);
    law = law_of(SG_SLIP_LINEAR);
    SG_CHECK(sg_servo_set_law(s, &law) == SG_OK);
    t = 1000;
    seq = 2;
    for (int i = 0; i < 200 && s->law.law.kind == SG_SLIP_LINEAR; i++) {  // 0.1 m/s: 19 mm in 23 pairs
        t += 8333;
        feed_ft(s, seq++, 1.0, t);
        feed_window(s, 0, 0.1f, 0.008333f, 7, t);
        feed_window(s, 1, 0.1f, 0.008333f, 7, t);
        sg_servo_tick(s, t, t);
    }
    sg_servo_get_law(s, &out);
    SG_CHECK(out.law.kind == SG_SLIP_HOLD && out.event == SG_LAW_EVENT_DONE && out.law.linear.done);
    SG_CHECK(out.law.linear.p >= 0.019 && out.law.linear.p < 0.019 + 0.1 * 0.008334);  // one pair past 19 mm at most
    SG_CHECK(out.event_f_d == fmin(out.law.linear.f_d, 45.0) && out.steps == 23);
    free(s);
}

int main(void)
{
    test_trapezoid();
    test_steps();
    test_law_pairs();
    test_law_fallbacks();
    return sg_test_finish();
}
