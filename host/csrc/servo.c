#define _GNU_SOURCE
#include "servo.h"

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <pthread.h>
#include <sched.h>
#include <stdlib.h>
#include <string.h>
#include <sys/epoll.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "sg/gripper_app.h"

enum {
    RDT_RECORD = 36,
    READ_CHUNK = 4096,
    GUARD_US = 150,                       // stop servicing I/O this long before a deadline, then sleep to it
    TAG_BOX = 10,                         // epoll tags: a link's index, TAG_BOX + a box's, TAG_WAKE
    TAG_WAKE = 20
};

static const uint32_t STATUS_SUMMARY = 0x80000000u;   // bit 31: some error (summary)
static const uint32_t STATUS_SATURATION = 0x00020000u; // bit 17: transducer saturation or A/D error
static const uint32_t STATUS_MONITOR = 0x00010000u;   // bit 16: a latched user threshold

/// Status word of a record whose data must not be used: transducer saturation or an A/D error (bit 17), a
/// device fault (any other bit but the monitor latch), or the summary bit alone. The latched monitor
/// condition on its own (0x80010000, a user threshold) leaves the data good.
static uint32_t status_saturated(uint32_t st) { return st & STATUS_SATURATION; }

static uint32_t status_fault(uint32_t st)
{
    const uint32_t fault_bits = st & ~(STATUS_SUMMARY | STATUS_SATURATION | STATUS_MONITOR);
    const int summary_alone = (st & STATUS_SUMMARY) && !(st & (STATUS_SATURATION | STATUS_MONITOR));
    return fault_bits != 0u || summary_alone;
}

/* ---------------------------------------------------------------------------------------------------- */
/* supervisor                                                                                           */

void sg_supervisor_default_config(sg_supervisor_config_t *cfg)
{
    cfg->ft_max_age_us = 50000u;
    cfg->max_force = 45.0f;
    cfg->velocity_max_age_us = 100000u;
}

void sg_supervisor_step(const sg_supervisor_config_t *cfg, const sg_supervisor_input_t *in,
                        sg_supervisor_output_t *out)
{
    uint32_t flags = 0;
    for (uint32_t k = 0; k < SG_SERVO_BOXES; k++) {
        const uint32_t sh = k;  // box k's flags are the k-th bit of each pair
        if (!in->ft_seen[k]) {
            flags |= (SG_SUP_FT1_NEVER | SG_SUP_FT1_STALE) << sh;
            continue;
        }
        const uint64_t age = in->now_us > in->ft_arrival_us[k] ? in->now_us - in->ft_arrival_us[k] : 0u;
        if (age > cfg->ft_max_age_us) { flags |= (uint32_t)SG_SUP_FT1_STALE << sh; }
        const uint32_t st = in->ft_status[k];
        if (status_saturated(st)) { flags |= (uint32_t)SG_SUP_FT1_SATURATED << sh; }
        if (status_fault(st)) { flags |= (uint32_t)SG_SUP_FT1_STATUS << sh; }
    }
    for (uint32_t k = 0; k < SG_SERVO_BOXES; k++) {
        const uint64_t age = in->now_us > in->window_arrival_us[k] ? in->now_us - in->window_arrival_us[k] : 0u;
        if (!in->window_seen[k] || age > cfg->velocity_max_age_us) { flags |= (uint32_t)SG_SUP_VEL1_STALE << k; }
    }
    float f_d = in->f_d;
    if (!isfinite(f_d)) {
        flags |= SG_SUP_FD_NONFINITE;
        f_d = isfinite(in->f_d_last) ? in->f_d_last : 0.0f;
    }
    if (f_d > cfg->max_force) {
        f_d = cfg->max_force;
        flags |= SG_SUP_FD_CLAMPED;
    } else if (f_d < -cfg->max_force) {
        f_d = -cfg->max_force;
        flags |= SG_SUP_FD_CLAMPED;
    }
    const uint32_t untrusted = SG_SUP_FT1_STALE | SG_SUP_FT2_STALE | SG_SUP_FT1_STATUS | SG_SUP_FT2_STATUS |
                               SG_SUP_FT1_SATURATED | SG_SUP_FT2_SATURATED;
    if (flags & untrusted) { flags |= SG_SUP_OPEN_LOOP; }
    if (!in->link_up) { flags |= SG_SUP_LINK_DOWN; }
    if (!in->link_up || (in->mode != SG_SERVO_FORCE && in->mode != SG_SERVO_OPEN)) { flags |= SG_SUP_NO_COMMAND; }
    out->flags = flags;
    out->f_d = f_d;
}

/* ---------------------------------------------------------------------------------------------------- */
/* the real-time part's state                                                                           */

struct sg_servo_rt {
    pthread_t thread;
    pthread_mutex_t mutex;
    pthread_cond_t windows_cond;
    volatile int running;
    int fd[SG_SERVO_LINKS];
    int pending_fd[SG_SERVO_LINKS];  ///< handed over by sg_servo_set_fd, installed by the thread; −2: none
    int ft_fd[SG_SERVO_BOXES];
    int wake[2];                     ///< pipe: Python queued bytes to send
    int epoll;                       ///< edge-triggered readiness of every fd above (see handle_io)
    uint8_t realtime, memory_locked;
    int32_t realtime_errno, mlock_errno;
    int dma_fd;                      ///< /dev/cpu_dma_latency held at 0 µs (no deep C-states), or −1
    int32_t dma_errno;
};

static void lock(sg_servo_t *self)
{
    if (self->rt != NULL) { pthread_mutex_lock(&self->rt->mutex); }
}

static void unlock(sg_servo_t *self)
{
    if (self->rt != NULL) { pthread_mutex_unlock(&self->rt->mutex); }
}

/* ---------------------------------------------------------------------------------------------------- */
/* core                                                                                                 */

void sg_servo_default_config(sg_servo_config_t *cfg)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->period_us = 2000u;
    sg_force_pi_default_config(&cfg->pi);
    sg_setpoint_default_config(&cfg->setpoint);
    sg_supervisor_default_config(&cfg->supervisor);
    for (uint32_t box = 0; box < SG_SERVO_BOXES; box++) {
        cfg->counts_per_force[box] = 1.0e6f;
        cfg->counts_per_torque[box] = 1.0e6f;
    }
    cfg->priority = 80;
    cfg->lock_memory = 1;
    cfg->spin_us = 100u;
}

sg_status_t sg_servo_init(sg_servo_t *self, const sg_servo_config_t *cfg)
{
    if (self == NULL || cfg == NULL) { return SG_ERR_NULL; }
    if (cfg->period_us < 500u || cfg->period_us > 10000u || cfg->supervisor.ft_max_age_us == 0u ||
        cfg->supervisor.velocity_max_age_us == 0u ||
        cfg->priority < 0 || cfg->priority > 99 || cfg->spin_us > cfg->period_us / 2u) {
        return SG_ERR_RANGE;
    }
    int nonfinite = !isfinite(cfg->supervisor.max_force), range = cfg->supervisor.max_force <= 0.0f;
    for (uint32_t box = 0; box < SG_SERVO_BOXES; box++) {  // each box has its own counts per unit
        nonfinite |= !isfinite(cfg->counts_per_force[box]) || !isfinite(cfg->counts_per_torque[box]);
        range |= cfg->counts_per_force[box] <= 0.0f || cfg->counts_per_torque[box] <= 0.0f;
    }
    if (nonfinite) { return SG_ERR_NONFINITE; }
    if (range) { return SG_ERR_RANGE; }
    struct sg_servo_rt *rt = self->rt;
    memset(self, 0, sizeof *self);
    self->rt = rt;
    self->cfg = *cfg;
    self->cfg.pi.dt = (float)cfg->period_us * 1e-6f;
    sg_status_t st = sg_force_pi_init(&self->pi, &self->cfg.pi);
    if (st != SG_OK) { return st; }
    st = sg_setpoint_init(&self->setpoint, &self->cfg.setpoint);
    if (st != SG_OK) { return st; }
    for (uint32_t i = 0; i < SG_SERVO_LINKS; i++) {
        sg_proto_decoder_init(&self->decoder[i]);
        self->link_up[i] = 1;
        self->link_open[i] = 1;
    }
    self->gripper_state = -1;
    return SG_OK;
}

sg_status_t sg_servo_set_target(sg_servo_t *self, uint8_t mode, float f_d)
{
    if (self == NULL) { return SG_ERR_NULL; }
    if (mode != SG_SERVO_IDLE && mode != SG_SERVO_FORCE && mode != SG_SERVO_OPEN) { return SG_ERR_RANGE; }
    if (!isfinite(f_d)) { return SG_ERR_NONFINITE; }
    lock(self);
    if (mode != self->mode) {
        sg_force_pi_reset(&self->pi);
        sg_setpoint_reset(&self->setpoint, 0.0f);
    }
    self->mode = mode;
    self->sine_amplitude = 0.0f;
    self->f_d_request = f_d;
    unlock(self);
    return SG_OK;
}

sg_status_t sg_servo_set_sine(sg_servo_t *self, float amplitude, float frequency, uint64_t start_us)
{
    if (self == NULL) { return SG_ERR_NULL; }
    if (!isfinite(amplitude) || !isfinite(frequency)) { return SG_ERR_NONFINITE; }
    const float nyquist = 0.5e6f / (float)self->cfg.period_us;
    if (amplitude < 0.0f || (amplitude > 0.0f && !(frequency > 0.0f && frequency < nyquist))) { return SG_ERR_RANGE; }
    lock(self);
    self->sine_amplitude = amplitude;
    self->sine_frequency = frequency;
    self->sine_start_us = start_us;
    unlock(self);
    return SG_OK;
}

sg_status_t sg_servo_set_law(sg_servo_t *self, const sg_slip_law_t *law)
{
    if (self == NULL || law == NULL) { return SG_ERR_NULL; }
    if (law->kind > SG_SLIP_HINGE) { return SG_ERR_RANGE; }
    lock(self);
    self->law.law = *law;
    self->law.idle_since_us = self->now_us;
    const double f_d = sg_slip_law_f_d(law);
    if (self->mode == SG_SERVO_FORCE && isfinite(f_d)) { self->f_d_request = (float)f_d; }
    unlock(self);
    return SG_OK;
}

void sg_servo_get_law(sg_servo_t *self, sg_servo_law_t *out)
{
    if (self == NULL || out == NULL) { return; }
    lock(self);
    *out = self->law;
    unlock(self);
}

static const uint32_t VEL_STALE[SG_SERVO_BOXES] = {SG_SUP_VEL1_STALE, SG_SUP_VEL2_STALE};
static const uint64_t IDLE_HOLD_US = 10000u;  // a hold with no finger's velocity steps this often

/// Fingers (bit k) whose board the supervisor found silent at the last tick.
static uint8_t stale_fingers(const sg_servo_t *self)
{
    return (uint8_t)(((self->flags & VEL_STALE[0]) ? 1u : 0u) | ((self->flags & VEL_STALE[1]) ? 2u : 0u));
}

/// Fingers (bit k) whose newest window waiting for its pair used fewer than two chips.
static uint8_t invalid_fingers(const sg_servo_law_t *l)
{
    return (uint8_t)(((l->pending[0] > 0 && !l->pending_valid[0]) ? 1u : 0u) |
                     ((l->pending[1] > 0 && !l->pending_valid[1]) ? 2u : 0u));
}

/// Signed average in {M} of a triple in {S1} and one in {S2} (its mirror image: (a, b, c) → (a, −b, −c)).
static void to_middle(const double a[3], const double b[3], double out[3])
{
    out[0] = 0.5 * (a[0] + b[0]);
    out[1] = 0.5 * (a[1] - b[1]);
    out[2] = 0.5 * (a[2] - b[2]);
}

/// The law becomes a hold from f_d (N), the event recorded.
static void law_to_hold(sg_servo_t *self, uint8_t event, uint8_t fingers, double f_d, uint64_t now_us)
{
    sg_servo_law_t *l = &self->law;
    l->event = event;
    l->event_from = l->law.kind;
    l->event_finger = fingers;
    l->event_us = now_us;
    l->event_flags = self->flags;
    sg_avoid_init(&l->law.hold, &l->law.hold.cfg, l->law.hold.contact, f_d);
    l->event_f_d = l->law.hold.f_d;
    l->events++;
    l->law.kind = SG_SLIP_HOLD;
    l->idle_since_us = now_us;
    if (self->mode == SG_SERVO_FORCE) { self->f_d_request = (float)l->law.hold.f_d; }
}

/// Any law but the hold falls back to one on no trustworthy F/T, a silent board or an invalid window.
static void law_check(sg_servo_t *self, uint64_t now_us)
{
    sg_servo_law_t *l = &self->law;
    if (l->law.kind == SG_SLIP_NONE || l->law.kind == SG_SLIP_HOLD) { return; }
    const uint8_t stale = stale_fingers(self), invalid = invalid_fingers(l);
    const double f_d = fmax((double)self->f_d_request, l->law.f_min);
    if (self->flags & SG_SUP_OPEN_LOOP) {
        law_to_hold(self, SG_LAW_EVENT_FT_STALE, 0, f_d, now_us);
    } else if (stale) {
        law_to_hold(self, SG_LAW_EVENT_VEL_STALE, stale, f_d, now_us);
    } else if (invalid) {
        law_to_hold(self, SG_LAW_EVENT_VEL_INVALID, invalid, f_d, now_us);
    }
}

/// One step of the law on the slip vm in {M} from the fingers in `fingers` (bit k), dt s.
static void law_step(sg_servo_t *self, uint8_t fingers, const double vm[3], double dt, uint64_t now_us)
{
    sg_servo_law_t *l = &self->law;
    double w[SG_SERVO_BOXES][3], f[3];
    for (uint32_t k = 0; k < SG_SERVO_BOXES; k++) {  // (F_x, F_y, T_z), tare removed, as the tick records them
        w[k][0] = (double)(self->box[k].wrench[0] - self->tare[k][0]);
        w[k][1] = (double)(self->box[k].wrench[1] - self->tare[k][1]);
        w[k][2] = (double)(self->box[k].wrench[5] - self->tare[k][5]);
    }
    to_middle(w[0], w[1], f);
    double f_d;
    switch (l->law.kind) {
    case SG_SLIP_HOLD: f_d = sg_avoid_step(&l->law.hold, f, vm); break;
    case SG_SLIP_LINEAR: f_d = sg_linear_slip_step(&l->law.linear, f, vm, dt); break;
    case SG_SLIP_ROTATE: f_d = sg_rotational_slip_step(&l->law.rotate, f, vm, dt); break;
    case SG_SLIP_HINGE: f_d = sg_hinge_step(&l->law.hinge, f, vm); break;
    default: return;
    }
    l->steps++;
    if (fingers == 3u) { l->pairs++; }
    if (self->mode == SG_SERVO_FORCE && isfinite(f_d)) { self->f_d_request = (float)f_d; }
    if ((l->law.kind == SG_SLIP_LINEAR && l->law.linear.done) || (l->law.kind == SG_SLIP_ROTATE && l->law.rotate.done)) {
        law_to_hold(self, SG_LAW_EVENT_DONE, 0, f_d, now_us);
    }
}

/// Steps the law when each finger that gives velocity has sent a window since the last step (the same
/// pairing for every law, so windows never pile up).
static void law_try_step(sg_servo_t *self, uint64_t now_us)
{
    sg_servo_law_t *l = &self->law;
    const uint8_t fingers = (uint8_t)(~(stale_fingers(self) | invalid_fingers(l)) & 3u);
    for (uint32_t k = 0; k < SG_SERVO_BOXES; k++) {
        if ((fingers & (1u << k)) && l->pending[k] == 0) { return; }  // a working finger's window is still to come
    }
    double v[SG_SERVO_BOXES][3] = {{0.0}}, dt = 0.0;
    for (uint32_t k = 0; k < SG_SERVO_BOXES; k++) {
        if (!(fingers & (1u << k))) { continue; }
        const double d = l->pending_dt[k];
        for (int a = 0; a < 3; a++) {
            v[k][a] = d > 0.0 ? l->pending_vdt[k][a] / d : (double)self->last_window[k].v[a];
        }
        dt += fingers == 3u ? 0.5 * d : d;
    }
    memset(l->pending_vdt, 0, sizeof l->pending_vdt);  // what a finger that gives no velocity sent is not used
    memset(l->pending_dt, 0, sizeof l->pending_dt);
    memset(l->pending, 0, sizeof l->pending);
    // only a hold goes on with one finger, or with none (no slip term: the load term still holds the object)
    if (fingers != 3u && l->law.kind != SG_SLIP_HOLD) { return; }
    double vm[3] = {0.0, 0.0, 0.0};
    if (fingers == 3u) {
        to_middle(v[0], v[1], vm);
    } else if (fingers == 1u) {  // one finger stands for v̄ (a rigid object slips alike at both pads)
        memcpy(vm, v[0], sizeof vm);
    } else if (fingers == 2u) {  // {S2} mirrored into {M}
        vm[0] = v[1][0], vm[1] = -v[1][1], vm[2] = -v[1][2];
    }
    l->idle_since_us = now_us;
    law_step(self, fingers, vm, dt, now_us);
}

/// A velocity window of finger k arrived: the fallbacks, then wait for its pair or step.
static void law_on_window(sg_servo_t *self, uint32_t k, const sg_servo_window_t *w)
{
    sg_servo_law_t *l = &self->law;
    for (int a = 0; a < 3; a++) { l->pending_vdt[k][a] += (double)w->v[a] * (double)w->dt; }
    l->pending_dt[k] += (double)w->dt;
    l->pending[k]++;
    l->pending_valid[k] = (uint8_t)(w->used_mask != 0u);
    law_check(self, w->arrival_us);
    law_try_step(self, w->arrival_us);
}

/// Every tick, after the supervisor: fallbacks on its flags, a pair completed by a board going silent, and
/// a hold with no finger's velocity stepped every 10 ms.
static void law_on_tick(sg_servo_t *self, uint64_t now_us)
{
    sg_servo_law_t *l = &self->law;
    if (l->law.kind == SG_SLIP_NONE) { return; }
    law_check(self, now_us);
    if (l->pending[0] > 0 || l->pending[1] > 0) { law_try_step(self, now_us); }
    if (l->law.kind == SG_SLIP_HOLD && stale_fingers(self) == 3u && now_us - l->idle_since_us >= IDLE_HOLD_US) {
        const double none[3] = {0.0, 0.0, 0.0};
        l->idle_since_us = now_us;
        law_step(self, 0u, none, 0.0, now_us);
    }
}

sg_status_t sg_servo_set_tare(sg_servo_t *self, const float *tare)
{
    if (self == NULL || tare == NULL) { return SG_ERR_NULL; }
    for (int i = 0; i < 12; i++) {
        if (!isfinite(tare[i])) { return SG_ERR_NONFINITE; }
    }
    lock(self);
    memcpy(self->tare, tare, sizeof self->tare);
    unlock(self);
    return SG_OK;
}

static void push_frame(sg_servo_t *self, uint32_t link, const sg_proto_frame_t *frame, uint64_t now_us)
{
    sg_servo_frame_ring_t *r = &self->frame_ring;
    if (r->head - r->tail >= SG_SERVO_FRAME_RING) {
        self->frame_overflow++;
        return;
    }
    sg_servo_frame_t *f = &r->item[r->head % SG_SERVO_FRAME_RING];
    f->arrival_us = now_us;
    f->link = (uint8_t)link;
    f->frame = *frame;
    r->head++;
}

static void on_frame(sg_servo_t *self, uint32_t link, const sg_proto_frame_t *frame, uint64_t now_us)
{
    if (link != SG_SERVO_GRIPPER && frame->id == SG_MSG_VELSENSE_TELEMETRY) {
        sg_msg_velsense_telemetry_t m;
        if (sg_proto_decode(frame, &m, sizeof m) != SG_OK) { return; }
        const uint32_t finger = link - 1u;
        sg_servo_window_t w;
        w.arrival_us = now_us;
        w.time_us = m.time_us;
        w.dt = m.dt;
        memcpy(w.v, m.v, sizeof w.v);
        w.residual = m.residual;
        memcpy(w.counts, m.counts, sizeof w.counts);
        w.valid_mask = m.valid_mask;
        w.used_mask = m.used_mask;
        w.rejected = m.rejected;
        w.flags = m.flags;
        self->last_window[finger] = w;
        self->windows[finger]++;
        sg_servo_window_ring_t *r = &self->window_ring[finger];
        if (r->head - r->tail >= SG_SERVO_WINDOW_RING) {
            self->window_overflow++;
        } else {
            r->item[r->head % SG_SERVO_WINDOW_RING] = w;
            r->head++;
        }
        law_on_window(self, finger, &w);
        if (self->rt != NULL) { pthread_cond_broadcast(&self->rt->windows_cond); }
    } else if (link == SG_SERVO_GRIPPER && frame->id == SG_MSG_GRIPPER_TELEMETRY) {
        sg_msg_gripper_telemetry_t m;
        if (sg_proto_decode(frame, &m, sizeof m) == SG_OK) { self->gripper_state = m.state; }
    }
    push_frame(self, link, frame, now_us);
}

static void feed_serial_locked(sg_servo_t *self, uint32_t link, const uint8_t *data, size_t len, uint64_t now_us)
{
    sg_proto_frame_t frame;
    size_t pos = 0;
    while (pos < len) {
        size_t used = 0;
        const int32_t got = sg_proto_decoder_push(&self->decoder[link], data + pos, len - pos, &used, &frame);
        pos += used;
        if (got == SG_PROTO_FRAME) { on_frame(self, link, &frame, now_us); }
        if (used == 0) { break; }  // cannot happen (push always consumes), but never loop forever
    }
}

void sg_servo_feed_serial(sg_servo_t *self, uint32_t link, const uint8_t *data, size_t len, uint64_t now_us)
{
    if (self == NULL || data == NULL || link >= SG_SERVO_LINKS) { return; }
    lock(self);
    feed_serial_locked(self, link, data, len, now_us);
    unlock(self);
}

static uint32_t be32(const uint8_t *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | (uint32_t)p[3];
}

static int got_bit(const sg_servo_box_t *b, uint32_t behind)
{
    return (b->got[behind / 8u] >> (behind % 8u)) & 1u;
}

/// Shifts the received-bitmap by `ahead` positions (a newer record arrived) and marks the new newest.
static void shift_got(sg_servo_box_t *b, uint32_t ahead)
{
    if (ahead >= SG_SERVO_SEQ_WINDOW) {
        memset(b->got, 0, sizeof b->got);
    } else {
        for (int32_t i = SG_SERVO_SEQ_WINDOW - 1; i >= 0; i--) {
            const int32_t from = i - (int32_t)ahead;
            const uint8_t bit = from >= 0 ? (uint8_t)got_bit(b, (uint32_t)from) : 0u;
            const uint32_t u = (uint32_t)i;
            b->got[u / 8u] = (uint8_t)((b->got[u / 8u] & ~(1u << (u % 8u))) | ((uint32_t)bit << (u % 8u)));
        }
    }
    b->got[0] |= 1u;
}

/// The SequenceTracker rules: 1 when the record is new and in order.
static int accept_seq(sg_servo_box_t *b, uint32_t seq)
{
    if (!b->seen) {
        b->seen = 1;
        b->last_seq = seq;
        memset(b->got, 0, sizeof b->got);
        b->got[0] = 1u;
        return 1;
    }
    const uint32_t ahead = seq - b->last_seq;
    if (ahead == 0) {
        b->stats.duplicates++;
        return 0;
    }
    if (ahead < 0x80000000u) {
        b->stats.lost += ahead - 1u;
        shift_got(b, ahead);
        b->last_seq = seq;
        return 1;
    }
    const uint32_t behind = 0u - ahead;
    if (behind < SG_SERVO_SEQ_WINDOW) {
        if (got_bit(b, behind)) {
            b->stats.duplicates++;
        } else {
            b->got[behind / 8u] |= (uint8_t)(1u << (behind % 8u));
            if (b->stats.lost > 0) { b->stats.lost--; }
            b->stats.out_of_order++;
        }
        return 0;
    }
    b->stats.restarts++;  // far behind: the box started a new stream
    b->last_seq = seq;
    memset(b->got, 0, sizeof b->got);
    b->got[0] = 1u;
    return 1;
}

void sg_servo_feed_ft(sg_servo_t *self, uint32_t box, const uint8_t *data, size_t len, uint64_t now_us)
{
    if (self == NULL || data == NULL || box >= SG_SERVO_BOXES) { return; }
    lock(self);
    sg_servo_box_t *b = &self->box[box];
    b->stats.packets++;
    if (len == 0 || len % RDT_RECORD != 0) {
        b->stats.malformed++;
        unlock(self);
        return;
    }
    for (size_t off = 0; off < len; off += RDT_RECORD) {
        const uint8_t *r = data + off;
        if (!accept_seq(b, be32(r))) { continue; }
        b->status = be32(r + 8);
        b->stats.records++;
        if (b->status != 0u) { b->stats.status_errors++; }
        // a saturated or faulted record is not data: its status is kept (the supervisor flags it), the newest
        // good wrench and its arrival stay, so the good data also goes stale after ft_max_age
        if (status_saturated(b->status) || status_fault(b->status)) { continue; }
        for (int a = 0; a < 6; a++) {
            const int32_t counts = (int32_t)be32(r + 12 + 4 * a);
            const float per = a < 3 ? self->cfg.counts_per_force[box] : self->cfg.counts_per_torque[box];
            b->wrench[a] = (float)((double)counts / (double)per);
        }
        b->arrival_us = now_us;
        b->good = 1;
    }
    unlock(self);
}

static void queue_locked(sg_servo_t *self, uint32_t link, const uint8_t *data, size_t len, int *ok)
{
    sg_servo_tx_t *q = &self->tx[link];
    if (q->len + len > SG_SERVO_TX_BYTES) {
        self->tx_overflow++;
        *ok = 0;
        return;
    }
    memcpy(q->data + q->len, data, len);
    q->len += (uint32_t)len;
    *ok = 1;
}

static void send_msg_locked(sg_servo_t *self, uint8_t id, const void *msg)
{
    uint8_t buf[SG_PROTO_MAX_ENCODED];
    size_t n = 0;
    self->command_seq++;
    if (sg_proto_encode(id, self->command_seq, msg, buf, sizeof buf, &n) == SG_OK) {
        int ok;
        queue_locked(self, SG_SERVO_GRIPPER, buf, n, &ok);
    }
}

static void tick_locked(sg_servo_t *self, uint64_t now_us, uint64_t deadline_us)
{
    sg_supervisor_input_t in;
    memset(&in, 0, sizeof in);
    in.now_us = now_us;
    for (uint32_t k = 0; k < SG_SERVO_BOXES; k++) {
        in.ft_arrival_us[k] = self->box[k].arrival_us;
        in.ft_seen[k] = self->box[k].stats.records > 0;
        in.ft_status[k] = self->box[k].status;
        in.window_arrival_us[k] = self->last_window[k].arrival_us;
        in.window_seen[k] = self->windows[k] > 0;
    }
    in.link_up = self->link_up[SG_SERVO_GRIPPER] && self->link_open[SG_SERVO_GRIPPER];
    in.mode = self->mode;
    in.f_d = self->f_d_request;
    if (self->sine_amplitude > 0.0f) {
        const double t = (double)(int64_t)(deadline_us - self->sine_start_us) * 1e-6;
        in.f_d += (float)((double)self->sine_amplitude * sin(6.283185307179586 * (double)self->sine_frequency * t));
    }
    in.f_d_last = self->f_d_last;
    sg_supervisor_output_t out;
    sg_supervisor_step(&self->cfg.supervisor, &in, &out);
    self->f_d_last = out.f_d;

    float w[SG_SERVO_BOXES][6];
    for (uint32_t k = 0; k < SG_SERVO_BOXES; k++) {
        for (int a = 0; a < 6; a++) { w[k][a] = self->box[k].wrench[a] - self->tare[k][a]; }
    }
    const float f_n = -0.5f * (w[0][2] + w[1][2]);
    float voltage = 0.0f;
    if (!(out.flags & SG_SUP_NO_COMMAND)) {
        const float dt = (float)self->cfg.period_us * 1e-6f;
        float f_c = out.f_d;
        if (self->mode == SG_SERVO_OPEN) {
            self->open_loop = 0;  // asked for: the voltage of f_d, no PI (reset when the mode was entered)
        } else if (out.flags & SG_SUP_OPEN_LOOP) {
            // no trustworthy measurement: the PI would integrate a frozen error; feed-forward only
            if (!self->open_loop) { sg_force_pi_reset(&self->pi); }
            self->open_loop = 1;
        } else {
            self->open_loop = 0;
            if (sg_force_pi_step(&self->pi, out.f_d, f_n, &f_c) != SG_OK) { f_c = out.f_d; }
        }
        voltage = sg_setpoint_from_force(&self->setpoint, f_c, dt);  // finite and within ±V_max, always
        if (self->rearm_pending) {
            send_msg_locked(self, SG_MSG_GRIPPER_ARM, NULL);
            self->rearm_pending = 0;
            self->rearms++;
        }
        sg_msg_gripper_command_t cmd = {voltage};
        send_msg_locked(self, SG_MSG_GRIPPER_COMMAND, &cmd);
    }
    self->ticks++;
    if (now_us > deadline_us + self->cfg.period_us) { self->late_ticks++; }
    self->now_us = now_us;
    self->flags = out.flags;
    self->f_n = f_n;
    self->voltage = voltage;
    law_on_tick(self, now_us);

    sg_servo_tick_ring_t *r = &self->tick_ring;
    if (r->head - r->tail >= SG_SERVO_TICK_RING) {
        self->tick_overflow++;
        return;
    }
    sg_servo_tick_t *t = &r->item[r->head % SG_SERVO_TICK_RING];
    t->t_us = now_us;
    t->deadline_us = deadline_us;
    t->flags = out.flags;
    t->mode = self->mode;
    t->gripper_state = self->gripper_state < 0 ? 255u : (uint8_t)self->gripper_state;
    t->command_seq = (out.flags & SG_SUP_NO_COMMAND) ? 0u : self->command_seq;
    t->f_d = out.f_d;
    t->f_n = f_n;
    t->voltage = voltage;
    memcpy(t->ft, w, sizeof t->ft);
    for (uint32_t k = 0; k < SG_SERVO_BOXES; k++) {
        t->ft_age[k] = self->box[k].good ? (float)((double)(now_us - self->box[k].arrival_us) * 1e-6) : -1.0f;
        memcpy(t->v[k], self->last_window[k].v, sizeof t->v[k]);
    }
    r->head++;
}

void sg_servo_tick(sg_servo_t *self, uint64_t now_us, uint64_t deadline_us)
{
    if (self == NULL) { return; }
    lock(self);
    tick_locked(self, now_us, deadline_us);
    unlock(self);
}

sg_status_t sg_servo_queue_tx(sg_servo_t *self, uint32_t link, const uint8_t *data, size_t len)
{
    if (self == NULL || data == NULL) { return SG_ERR_NULL; }
    if (link >= SG_SERVO_LINKS) { return SG_ERR_RANGE; }
    int ok;
    lock(self);
    queue_locked(self, link, data, len, &ok);
    unlock(self);
    if (ok && self->rt != NULL) {
        const uint8_t one = 1;
        (void)!write(self->rt->wake[1], &one, 1);  // a full pipe already wakes the thread
    }
    return ok ? SG_OK : SG_ERR_RANGE;
}

static size_t take_locked(sg_servo_t *self, uint32_t link, uint8_t *out, size_t cap)
{
    sg_servo_tx_t *q = &self->tx[link];
    const size_t n = q->len < cap ? q->len : cap;
    memcpy(out, q->data, n);
    memmove(q->data, q->data + n, q->len - n);
    q->len -= (uint32_t)n;
    return n;
}

size_t sg_servo_take_tx(sg_servo_t *self, uint32_t link, uint8_t *out, size_t cap)
{
    if (self == NULL || out == NULL || link >= SG_SERVO_LINKS) { return 0; }
    lock(self);
    const size_t n = take_locked(self, link, out, cap);
    unlock(self);
    return n;
}

static void link_failed_locked(sg_servo_t *self, uint32_t link)
{
    if (self->link_up[link]) { self->link_failures[link]++; }
    self->link_up[link] = 0;
    self->tx[link].len = 0;  // nothing queued for a cable that is gone survives it
    sg_proto_decoder_resync(&self->decoder[link]);  // a frame cut by the unplug must not swallow the next
}

/// The link works again (a new fd): the gripper in a commanding mode (FORCE, OPEN) is re-armed before the
/// next command, with the PI started afresh.
static void link_restored_locked(sg_servo_t *self, uint32_t link)
{
    self->link_up[link] = 1;
    sg_proto_decoder_resync(&self->decoder[link]);
    if (link == SG_SERVO_GRIPPER && (self->mode == SG_SERVO_FORCE || self->mode == SG_SERVO_OPEN)) {
        self->rearm_pending = 1;
        sg_force_pi_reset(&self->pi);
    }
}

void sg_servo_set_link_failed(sg_servo_t *self, uint32_t link, uint8_t failed)
{
    if (self == NULL || link >= SG_SERVO_LINKS) { return; }
    lock(self);
    if (failed) {
        link_failed_locked(self, link);
    } else if (!self->link_up[link]) {
        link_restored_locked(self, link);
    }
    unlock(self);
}

uint32_t sg_servo_drain_ticks(sg_servo_t *self, sg_servo_tick_t *out, uint32_t cap)
{
    if (self == NULL || out == NULL) { return 0; }
    lock(self);
    sg_servo_tick_ring_t *r = &self->tick_ring;
    uint32_t n = 0;
    while (n < cap && r->tail < r->head) { out[n++] = r->item[r->tail++ % SG_SERVO_TICK_RING]; }
    unlock(self);
    return n;
}

uint32_t sg_servo_drain_windows(sg_servo_t *self, uint32_t finger, sg_servo_window_t *out, uint32_t cap)
{
    if (self == NULL || out == NULL || finger >= SG_SERVO_BOXES) { return 0; }
    lock(self);
    sg_servo_window_ring_t *r = &self->window_ring[finger];
    uint32_t n = 0;
    while (n < cap && r->tail < r->head) { out[n++] = r->item[r->tail++ % SG_SERVO_WINDOW_RING]; }
    unlock(self);
    return n;
}

uint32_t sg_servo_drain_frames(sg_servo_t *self, sg_servo_frame_t *out, uint32_t cap)
{
    if (self == NULL || out == NULL) { return 0; }
    lock(self);
    sg_servo_frame_ring_t *r = &self->frame_ring;
    uint32_t n = 0;
    while (n < cap && r->tail < r->head) { out[n++] = r->item[r->tail++ % SG_SERVO_FRAME_RING]; }
    unlock(self);
    return n;
}

void sg_servo_snapshot(sg_servo_t *self, sg_servo_snapshot_t *out)
{
    if (self == NULL || out == NULL) { return; }
    memset(out, 0, sizeof *out);
    lock(self);
    out->now_us = self->now_us;
    out->ticks = self->ticks;
    out->late_ticks = self->late_ticks;
    out->skipped_periods = self->skipped_periods;
    out->flags = self->flags;
    out->mode = self->mode;
    out->f_d = self->f_d_last;
    out->f_n = self->f_n;
    out->voltage = self->voltage;
    for (uint32_t k = 0; k < SG_SERVO_BOXES; k++) {
        for (int a = 0; a < 6; a++) { out->ft[k][a] = self->box[k].wrench[a] - self->tare[k][a]; }
        out->ft_arrival_us[k] = self->box[k].arrival_us;
        out->ft_seen[k] = self->box[k].stats.records > 0;
        out->ft_status[k] = self->box[k].status;
        out->box[k] = self->box[k].stats;
        out->window_arrival_us[k] = self->windows[k] ? self->last_window[k].arrival_us : 0u;
        out->windows[k] = self->windows[k];
    }
    for (uint32_t i = 0; i < SG_SERVO_LINKS; i++) {
        out->link_up[i] = self->link_up[i];
        out->link_open[i] = self->link_open[i];
        out->link_failures[i] = self->link_failures[i];
        out->decoder[i] = self->decoder[i];
    }
    out->rearms = self->rearms;
    out->tick_overflow = self->tick_overflow;
    out->window_overflow = self->window_overflow;
    out->frame_overflow = self->frame_overflow;
    out->tx_overflow = self->tx_overflow;
    out->gripper_state = self->gripper_state;
    if (self->rt != NULL) {
        out->realtime = self->rt->realtime;
        out->memory_locked = self->rt->memory_locked;
        out->realtime_errno = self->rt->realtime_errno;
        out->mlock_errno = self->rt->mlock_errno;
        out->cpu_latency_held = self->rt->dma_fd >= 0;
        out->cpu_latency_errno = self->rt->dma_errno;
        out->running = (uint8_t)(self->rt->running != 0);
    }
    unlock(self);
}

/* ---------------------------------------------------------------------------------------------------- */
/* real time                                                                                            */

uint64_t sg_servo_monotonic_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

static struct timespec to_timespec(uint64_t us)
{
    struct timespec ts;
    ts.tv_sec = (time_t)(us / 1000000u);
    ts.tv_nsec = (long)(us % 1000000u) * 1000L;
    return ts;
}

static void set_nonblocking(int fd)
{
    if (fd >= 0) { (void)fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK); }
}

static void mark_failed(sg_servo_t *self, uint32_t link)
{
    pthread_mutex_lock(&self->rt->mutex);
    link_failed_locked(self, link);
    pthread_mutex_unlock(&self->rt->mutex);
}

/// Reads everything a serial link has now; marks it failed on EIO (a pty or USB device that went away).
/// A read of 0 bytes is no data, not an end: a terminal set up with VMIN = 0 (as pyserial leaves it) says
/// "nothing now" that way; a hang-up shows as EIO or as EPOLLHUP.
static void read_link(sg_servo_t *self, uint32_t link, uint64_t now_us)
{
    struct sg_servo_rt *rt = self->rt;
    uint8_t buf[READ_CHUNK];
    for (;;) {
        const int fd = rt->fd[link];
        if (fd < 0) { return; }
        const ssize_t n = read(fd, buf, sizeof buf);
        if (n > 0) {
            pthread_mutex_lock(&rt->mutex);
            feed_serial_locked(self, link, buf, (size_t)n, now_us);
            pthread_mutex_unlock(&rt->mutex);
            if ((size_t)n < sizeof buf) { return; }
            continue;
        }
        if (n == 0 || errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) { return; }
        mark_failed(self, link);
        return;
    }
}

static void read_box(sg_servo_t *self, uint32_t box, uint64_t now_us)
{
    uint8_t buf[40 * RDT_RECORD + 4];
    for (;;) {
        const ssize_t n = recv(self->rt->ft_fd[box], buf, sizeof buf, MSG_DONTWAIT);
        if (n < 0) { return; }  // EAGAIN, or ICMP refused (the box is not there: stale, as it should be)
        sg_servo_feed_ft(self, box, buf, (size_t)n, now_us);
    }
}

/// Writes what is queued for each link (a link that fails here is marked like a failed read).
static void write_links(sg_servo_t *self)
{
    struct sg_servo_rt *rt = self->rt;
    uint8_t buf[SG_SERVO_TX_BYTES];
    for (uint32_t link = 0; link < SG_SERVO_LINKS; link++) {
        if (rt->fd[link] < 0) { continue; }
        pthread_mutex_lock(&rt->mutex);
        const int up = self->link_up[link];
        const size_t n = up ? take_locked(self, link, buf, sizeof buf) : 0u;
        pthread_mutex_unlock(&rt->mutex);
        size_t off = 0;
        while (off < n) {
            const ssize_t w = write(rt->fd[link], buf + off, n - off);
            if (w > 0) {
                off += (size_t)w;
            } else if (w < 0 && errno == EINTR) {
                continue;
            } else if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
                pthread_mutex_lock(&rt->mutex);
                self->tx_overflow++;  // the device does not take bytes: what is left is dropped, counted
                pthread_mutex_unlock(&rt->mutex);
                break;
            } else {
                pthread_mutex_lock(&rt->mutex);
                link_failed_locked(self, link);
                pthread_mutex_unlock(&rt->mutex);
                break;
            }
        }
    }
}

/// Adds `fd` to the thread's epoll set under `tag` (edge-triggered; no-op for −1).
static void watch(struct sg_servo_rt *rt, int fd, uint32_t tag)
{
    if (fd < 0) { return; }
    struct epoll_event ev;
    memset(&ev, 0, sizeof ev);
    ev.events = EPOLLIN | EPOLLET;
    ev.data.u32 = tag;
    (void)epoll_ctl(rt->epoll, EPOLL_CTL_ADD, fd, &ev);
}

/// Takes `fd` out of the epoll set and closes it (a dup held elsewhere would otherwise keep it watched).
static void unwatch_close(struct sg_servo_rt *rt, int fd)
{
    if (fd < 0) { return; }
    (void)epoll_ctl(rt->epoll, EPOLL_CTL_DEL, fd, NULL);
    close(fd);
}

/// Installs fds handed over by sg_servo_set_fd (the thread is the only one that closes fds).
static void install_fds(sg_servo_t *self)
{
    struct sg_servo_rt *rt = self->rt;
    pthread_mutex_lock(&rt->mutex);
    for (uint32_t link = 0; link < SG_SERVO_LINKS; link++) {
        if (rt->pending_fd[link] == -2) { continue; }
        unwatch_close(rt, rt->fd[link]);
        rt->fd[link] = rt->pending_fd[link];
        rt->pending_fd[link] = -2;
        self->link_open[link] = rt->fd[link] >= 0;
        if (rt->fd[link] >= 0) {
            watch(rt, rt->fd[link], link);
            link_restored_locked(self, link);
        }
    }
    pthread_mutex_unlock(&rt->mutex);
}

/// Waits up to `until_us` (now or earlier: no wait) for readiness and services what is ready: reads the
/// links and boxes that have data, writes what Python queued.
///
/// Readiness is edge-triggered epoll, and a serial fd is read only after it reported data. A terminal
/// (pty, USB CDC or FTDI tty) that is read or polled while empty waits in the kernel for the tty's
/// flip-buffer work item (n_tty's tty_buffer_flush_work), which a normal-priority kworker runs: the loop
/// inherited that kworker's scheduling delay, up to 2 ms on a busy machine (traced with sched_switch:
/// the servo thread in D state until a kworker woke it). epoll asks the fd again only after a wake-up,
/// when data is there.
static void handle_io(sg_servo_t *self, uint64_t until_us)
{
    struct sg_servo_rt *rt = self->rt;
    install_fds(self);
    struct epoll_event ev[SG_SERVO_LINKS + SG_SERVO_BOXES + 1];
    const uint64_t now = sg_servo_monotonic_us();
    const struct timespec left = to_timespec(until_us > now ? until_us - now : 0u);
    const int ready = epoll_pwait2(rt->epoll, ev, (int)(sizeof ev / sizeof ev[0]), &left, NULL);
    if (ready <= 0) { return; }  // timeout, or EINTR
    const uint64_t stamp = sg_servo_monotonic_us();
    for (int i = 0; i < ready; i++) {
        const uint32_t tag = ev[i].data.u32;
        if (tag < SG_SERVO_LINKS) {
            pthread_mutex_lock(&rt->mutex);
            const int up = self->link_up[tag];
            pthread_mutex_unlock(&rt->mutex);
            if (!up) { continue; }  // switched off: its data waits for the next edge after it is back
            read_link(self, tag, stamp);
            if (ev[i].events & (EPOLLHUP | EPOLLERR)) { mark_failed(self, tag); }
        } else if (tag < TAG_WAKE) {
            read_box(self, tag - TAG_BOX, stamp);
        } else {
            uint8_t drain[64];
            while (read(rt->wake[0], drain, sizeof drain) > 0) {}
            write_links(self);
        }
    }
}

/// Services reads (and queued writes) until `until_us`.
static void service_io(sg_servo_t *self, uint64_t until_us)
{
    while (self->rt->running && sg_servo_monotonic_us() < until_us) { handle_io(self, until_us); }
}

static void *servo_main(void *arg)
{
    sg_servo_t *self = arg;
    struct sg_servo_rt *rt = self->rt;
    (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);  // a normal thread's 50 µs slack is a period's 2.5 %
    const uint64_t period = self->cfg.period_us;
    uint64_t deadline = sg_servo_monotonic_us() + period;
    while (rt->running) {
        service_io(self, deadline > GUARD_US ? deadline - GUARD_US : deadline);
        // sleep to just before the deadline, then spin to it when the thread runs SCHED_FIFO (a timer
        // wake-up on a virtual machine comes up to ~150 µs late at p99; the spin takes that off)
        const uint64_t spin = rt->realtime ? self->cfg.spin_us : 0u;
        const struct timespec due = to_timespec(deadline > spin ? deadline - spin : deadline);
        while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &due, NULL) == EINTR) {}
        while (spin > 0 && sg_servo_monotonic_us() < deadline) {}
        handle_io(self, 0u);  // what arrived during the sleep and the spin, without waiting
        const uint64_t now = sg_servo_monotonic_us();
        pthread_mutex_lock(&rt->mutex);
        tick_locked(self, now, deadline);
        pthread_mutex_unlock(&rt->mutex);
        write_links(self);
        deadline += period;
        const uint64_t after = sg_servo_monotonic_us();
        if (after > deadline + period) {  // more than a period behind: no burst of catch-up ticks
            const uint64_t skip = (after - deadline) / period;
            pthread_mutex_lock(&rt->mutex);
            self->skipped_periods += skip;
            pthread_mutex_unlock(&rt->mutex);
            deadline += skip * period;
        }
    }
    return NULL;
}

sg_status_t sg_servo_start(sg_servo_t *self, int gripper_fd, int velsense1_fd, int velsense2_fd, int ft1_fd,
                           int ft2_fd)
{
    if (self == NULL) { return SG_ERR_NULL; }
    if (self->rt != NULL) { return SG_ERR_STATE; }
    struct sg_servo_rt *rt = calloc(1, sizeof *rt);
    if (rt == NULL) { return SG_ERR_RANGE; }
    const int fds[SG_SERVO_LINKS] = {gripper_fd, velsense1_fd, velsense2_fd};
    for (uint32_t i = 0; i < SG_SERVO_LINKS; i++) {
        rt->fd[i] = fds[i];
        rt->pending_fd[i] = -2;
        set_nonblocking(fds[i]);
        self->link_open[i] = fds[i] >= 0;
        self->link_up[i] = 1;
    }
    rt->ft_fd[0] = ft1_fd;
    rt->ft_fd[1] = ft2_fd;
    set_nonblocking(ft1_fd);
    set_nonblocking(ft2_fd);
    if (pipe(rt->wake) != 0) {
        free(rt);
        return SG_ERR_RANGE;
    }
    rt->epoll = epoll_create1(EPOLL_CLOEXEC);
    if (rt->epoll < 0) {
        close(rt->wake[0]);
        close(rt->wake[1]);
        free(rt);
        return SG_ERR_RANGE;
    }
    set_nonblocking(rt->wake[0]);
    set_nonblocking(rt->wake[1]);
    for (uint32_t i = 0; i < SG_SERVO_LINKS; i++) { watch(rt, rt->fd[i], i); }
    for (uint32_t k = 0; k < SG_SERVO_BOXES; k++) { watch(rt, rt->ft_fd[k], TAG_BOX + k); }
    watch(rt, rt->wake[0], TAG_WAKE);
    pthread_mutexattr_t ma;
    pthread_mutexattr_init(&ma);
    (void)pthread_mutexattr_setprotocol(&ma, PTHREAD_PRIO_INHERIT);  // a Python caller never blocks the loop long
    pthread_mutex_init(&rt->mutex, &ma);
    pthread_mutexattr_destroy(&ma);
    pthread_cond_init(&rt->windows_cond, NULL);
    rt->dma_fd = -1;
    if (self->cfg.priority > 0) {
        // PM QoS: while this fd is open the CPUs stay out of deep idle states, whose exit latency (a VM's
        // halted vCPU above all) made an idle machine wake the loop up to ~180 µs late at p99
        const int fd = open("/dev/cpu_dma_latency", O_WRONLY | O_CLOEXEC);
        const int32_t zero = 0;
        if (fd >= 0 && write(fd, &zero, sizeof zero) == (ssize_t)sizeof zero) {
            rt->dma_fd = fd;
        } else {
            rt->dma_errno = errno;
            if (fd >= 0) { close(fd); }
        }
    }
    if (self->cfg.lock_memory) {
        if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
            rt->memory_locked = 1;
        } else {
            rt->mlock_errno = errno;
        }
    }
    rt->running = 1;
    self->rt = rt;
    pthread_attr_t attr;
    pthread_attr_init(&attr);
    int started = pthread_create(&rt->thread, &attr, servo_main, self);
    pthread_attr_destroy(&attr);
    if (started != 0) {
        self->rt = NULL;
        if (rt->memory_locked) { munlockall(); }
        if (rt->dma_fd >= 0) { close(rt->dma_fd); }
        close(rt->wake[0]);
        close(rt->wake[1]);
        close(rt->epoll);
        pthread_mutex_destroy(&rt->mutex);
        pthread_cond_destroy(&rt->windows_cond);
        free(rt);
        return SG_ERR_RANGE;
    }
    if (self->cfg.priority > 0) {
        struct sched_param sp;
        memset(&sp, 0, sizeof sp);
        sp.sched_priority = self->cfg.priority;
        const int err = pthread_setschedparam(rt->thread, SCHED_FIFO, &sp);
        pthread_mutex_lock(&rt->mutex);
        rt->realtime = err == 0;
        rt->realtime_errno = err;
        pthread_mutex_unlock(&rt->mutex);
    }
    return SG_OK;
}

sg_status_t sg_servo_set_fd(sg_servo_t *self, uint32_t link, int fd)
{
    if (self == NULL || self->rt == NULL) { return SG_ERR_STATE; }
    if (link >= SG_SERVO_LINKS) { return SG_ERR_RANGE; }
    set_nonblocking(fd);
    pthread_mutex_lock(&self->rt->mutex);
    if (self->rt->pending_fd[link] >= 0) { close(self->rt->pending_fd[link]); }  // never installed
    self->rt->pending_fd[link] = fd;
    pthread_mutex_unlock(&self->rt->mutex);
    const uint8_t one = 1;
    (void)!write(self->rt->wake[1], &one, 1);
    return SG_OK;
}

uint64_t sg_servo_wait_windows(sg_servo_t *self, uint64_t seen, uint32_t timeout_us)
{
    if (self == NULL) { return 0; }
    if (self->rt == NULL) { return self->windows[0] + self->windows[1]; }
    struct sg_servo_rt *rt = self->rt;
    struct timespec until;
    clock_gettime(CLOCK_REALTIME, &until);  // pthread_cond_timedwait's default clock
    const uint64_t ns = (uint64_t)until.tv_nsec + (uint64_t)timeout_us * 1000u;
    until.tv_sec += (time_t)(ns / 1000000000u);
    until.tv_nsec = (long)(ns % 1000000000u);
    pthread_mutex_lock(&rt->mutex);
    while (self->windows[0] + self->windows[1] <= seen && rt->running) {
        if (pthread_cond_timedwait(&rt->windows_cond, &rt->mutex, &until) == ETIMEDOUT) { break; }
    }
    const uint64_t n = self->windows[0] + self->windows[1];
    pthread_mutex_unlock(&rt->mutex);
    return n;
}

void sg_servo_stop(sg_servo_t *self)
{
    if (self == NULL || self->rt == NULL) { return; }
    struct sg_servo_rt *rt = self->rt;
    rt->running = 0;
    const uint8_t one = 1;
    (void)!write(rt->wake[1], &one, 1);
    pthread_join(rt->thread, NULL);
    install_fds(self);
    write_links(self);  // what was queued last (a DISARM) still goes out
    pthread_mutex_lock(&rt->mutex);
    pthread_cond_broadcast(&rt->windows_cond);
    pthread_mutex_unlock(&rt->mutex);
    for (uint32_t i = 0; i < SG_SERVO_LINKS; i++) {
        if (rt->fd[i] >= 0) { close(rt->fd[i]); }
        if (rt->pending_fd[i] >= 0) { close(rt->pending_fd[i]); }
    }
    for (uint32_t k = 0; k < SG_SERVO_BOXES; k++) {
        if (rt->ft_fd[k] >= 0) { close(rt->ft_fd[k]); }
    }
    close(rt->wake[0]);
    close(rt->wake[1]);
    close(rt->epoll);
    if (rt->dma_fd >= 0) { close(rt->dma_fd); }
    if (rt->memory_locked) { munlockall(); }
    self->rt = NULL;
    pthread_mutex_destroy(&rt->mutex);
    pthread_cond_destroy(&rt->windows_cond);
    free(rt);
    for (uint32_t i = 0; i < SG_SERVO_LINKS; i++) { self->link_open[i] = 0; }
}
