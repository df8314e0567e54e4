#define _POSIX_C_SOURCE 200809L
#include "sim_netft.h"

#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <netinet/in.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

static uint64_t mix(uint64_t x)
{
    // splitmix64: turns a small seed into a well-spread PRNG state
    x += 0x9E3779B97F4A7C15ull;
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
    return x ^ (x >> 31);
}

static double uniform(uint64_t *s)
{
    // xorshift64*: small, fast, deterministic across platforms
    *s ^= *s >> 12;
    *s ^= *s << 25;
    *s ^= *s >> 27;
    return (double)((*s * 2685821657736338717ull) >> 11) * (1.0 / 9007199254740992.0);
}

void sg_sim_netft_default_config(sg_sim_netft_config_t *cfg, uint64_t seed)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->rate_hz = 1000.0;
    cfg->internal_rate_hz = 7000.0;
    cfg->counts_per_force = 1.0e6;
    cfg->counts_per_torque = 1.0e6;
    cfg->records_per_packet = 1u;
    cfg->first_rdt_sequence = 1u;
    cfg->max_lag_us = 50000u;
    uint64_t s = mix(seed) | 1u;
    cfg->ppm = 200.0 * uniform(&s) - 100.0;
    cfg->phase_us = uniform(&s) * 1.0e6 / cfg->rate_hz;
    cfg->seed = mix(seed ^ 0x5EED5EEDull);
}

int32_t sg_sim_netft_init(sg_sim_netft_t *self, const sg_sim_netft_config_t *cfg, uint64_t now_us)
{
    memset(self, 0, sizeof *self);
    self->fd = -1;
    if (!(cfg->rate_hz > 0.0 && cfg->rate_hz <= 7000.0) || !(fabs(cfg->ppm) <= 1000.0) ||
        !(cfg->internal_rate_hz > 0.0) || !(cfg->counts_per_force > 0.0) || !isfinite(cfg->counts_per_force) ||
        !(cfg->counts_per_torque > 0.0) || !isfinite(cfg->counts_per_torque) || cfg->records_per_packet < 1u ||
        cfg->records_per_packet > SG_SIM_NETFT_MAX_RECORDS) {
        return -1;
    }
    self->cfg = *cfg;
    self->period_us = 1.0e6 / (cfg->rate_hz * (1.0 + cfg->ppm * 1.0e-6));
    if (!(cfg->phase_us >= 0.0 && cfg->phase_us < self->period_us + 1.0)) { return -1; }
    self->power_on_us = now_us;
    self->last_service_us = now_us;
    self->rng = cfg->seed != 0 ? cfg->seed : 0x9E3779B97F4A7C15ull;
    self->per_packet = 1u;
    self->rdt_sequence = cfg->first_rdt_sequence;
    return 0;
}

/// The first grid time (host µs) at or after t: power_on + phase + k·period.
static double grid_at_or_after(const sg_sim_netft_t *self, uint64_t t)
{
    const double origin = (double)self->power_on_us + self->cfg.phase_us;
    const double k = ceil(((double)t - origin) / self->period_us);
    return origin + (k > 0.0 ? k : 0.0) * self->period_us;
}

static void put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 24);
    p[1] = (uint8_t)(v >> 16);
    p[2] = (uint8_t)(v >> 8);
    p[3] = (uint8_t)v;
}

void sg_sim_netft_encode_record(uint8_t *out, uint32_t rdt_sequence, uint32_t ft_sequence,
                                uint32_t status, const int32_t counts[6])
{
    put32(out, rdt_sequence);
    put32(out + 4, ft_sequence);
    put32(out + 8, status);
    for (int a = 0; a < 6; a++) { put32(out + 12 + 4 * a, (uint32_t)counts[a]); }
}

/// Raw counts (before bias) of a wrench as doubles: NaN → 0.
static void raw_counts(const sg_sim_netft_t *self, const double wrench[6], double raw[6])
{
    for (int a = 0; a < 6; a++) {
        const double v = wrench != NULL ? wrench[a] * (a < 3 ? self->cfg.counts_per_force : self->cfg.counts_per_torque)
                                        : 0.0;
        raw[a] = isnan(v) ? 0.0 : v;
    }
}

static int32_t saturate(double v)
{
    if (isnan(v)) { return 0; }
    if (v >= 2147483647.0) { return INT32_MAX; }
    if (v <= -2147483648.0) { return INT32_MIN; }
    return (int32_t)rint(v);  // the default rounding mode: half to even
}

void sg_sim_netft_counts(const sg_sim_netft_t *self, const double wrench[6], int32_t counts[6])
{
    double raw[6];
    raw_counts(self, wrench, raw);
    for (int a = 0; a < 6; a++) { counts[a] = saturate(raw[a]); }
}

uint32_t sg_sim_netft_ft_sequence(const sg_sim_netft_t *self, uint64_t now_us)
{
    const double t = (double)(now_us - self->power_on_us) * 1.0e-6 * (1.0 + self->cfg.ppm * 1.0e-6);
    return (uint32_t)fmod(floor(t * self->cfg.internal_rate_hz), 4294967296.0);
}

static void emit(sg_sim_netft_t *self, const uint8_t *data, size_t len)
{
    if (!self->has_client) { return; }
    if (self->send != NULL) { self->send(self->send_ctx, data, len, self->client_addr, self->client_port); }
    self->stats.packets_sent++;
}

/// The pending records as one datagram, through the fault switches (three draws per datagram, in the
/// order drop, reorder, duplicate, as SimulatedNetFT).
static void flush_pending(sg_sim_netft_t *self)
{
    if (self->pending_records == 0) { return; }
    const size_t len = (size_t)self->pending_records * SG_SIM_NETFT_RECORD_BYTES;
    self->pending_records = 0;
    const double r_drop = uniform(&self->rng), r_reorder = uniform(&self->rng), r_dup = uniform(&self->rng);
    if (r_drop < self->faults.drop_rate) {
        self->stats.dropped++;
        return;
    }
    if (!self->has_held && r_reorder < self->faults.reorder_rate) {
        memcpy(self->held, self->pending, len);
        self->held_len = (uint32_t)len;
        self->has_held = 1;
        self->stats.reordered++;
        return;
    }
    emit(self, self->pending, len);
    if (r_dup < self->faults.duplicate_rate) {
        emit(self, self->pending, len);
        self->stats.duplicated++;
    }
    if (self->has_held) {
        emit(self, self->held, self->held_len);
        self->has_held = 0;
    }
}

static void account_streaming(sg_sim_netft_t *self, uint64_t now_us)
{
    if (self->streaming && !self->faults.paused && now_us > self->last_service_us) {
        self->stats.streaming_us += now_us - self->last_service_us;
    }
    self->last_service_us = now_us;
}

static void end_stream(sg_sim_netft_t *self)
{
    flush_pending(self);
    if (self->has_held) {
        emit(self, self->held, self->held_len);
        self->has_held = 0;
    }
    self->streaming = 0;
}

int32_t sg_sim_netft_request(sg_sim_netft_t *self, const uint8_t *data, size_t len, uint32_t addr, uint16_t port,
                             uint64_t now_us, const double wrench[6])
{
    if ((addr >> 24) != 127u) { return -2; }
    if (data == NULL || len != SG_SIM_NETFT_REQUEST_BYTES || data[0] != 0x12 || data[1] != 0x34) {
        self->stats.bad_requests++;
        return -1;
    }
    account_streaming(self, now_us);
    const uint16_t command = (uint16_t)((data[2] << 8) | data[3]);
    const uint32_t count = (uint32_t)data[4] << 24 | (uint32_t)data[5] << 16 | (uint32_t)data[6] << 8 | data[7];
    self->stats.requests++;
    switch (command) {
    case SG_SIM_NETFT_CMD_START_REALTIME:
    case SG_SIM_NETFT_CMD_START_BUFFERED:
    case SG_SIM_NETFT_CMD_START_MULTIUNIT:
        if (self->streaming) { end_stream(self); }
        if (!self->has_client || self->client_addr != addr || self->client_port != port) {
            if (self->has_client) { self->stats.takeovers++; }
            self->stats.new_clients++;
        }
        self->has_client = 1;
        self->client_addr = addr;
        self->client_port = port;
        self->rdt_sequence = self->cfg.first_rdt_sequence;
        self->counted = count != 0;
        self->remaining = count;
        self->per_packet = command == SG_SIM_NETFT_CMD_START_BUFFERED ? self->cfg.records_per_packet : 1u;
        self->pending_records = 0;
        self->streaming = 1;
        self->was_paused = self->faults.paused;
        self->next_due_us = grid_at_or_after(self, now_us);  // the first record at the box's next tick
        break;
    case SG_SIM_NETFT_CMD_STOP:
        if (self->streaming) { end_stream(self); }
        break;
    case SG_SIM_NETFT_CMD_SET_BIAS:
        raw_counts(self, wrench, self->bias);
        break;
    case SG_SIM_NETFT_CMD_RESET_LATCH:
        self->latched = 0;
        break;
    default:  // the real box ignores what it does not know
        break;
    }
    return command;
}

uint64_t sg_sim_netft_next_due(const sg_sim_netft_t *self)
{
    if (!self->streaming || self->faults.paused) { return UINT64_MAX; }
    return (uint64_t)ceil(self->next_due_us);
}

void sg_sim_netft_trip_monitor(sg_sim_netft_t *self) { self->latched |= SG_SIM_NETFT_STATUS_MONITOR; }

static void emit_record(sg_sim_netft_t *self, uint64_t now_us, const double raw[6])
{
    int32_t counts[6];
    for (int a = 0; a < 6; a++) { counts[a] = saturate(raw[a] - self->bias[a]); }
    const uint32_t status = self->faults.status_bits | self->latched;
    if (self->pending_records == 0) { self->pending_first = self->rdt_sequence; }
    sg_sim_netft_encode_record(self->pending + (size_t)self->pending_records * SG_SIM_NETFT_RECORD_BYTES,
                               self->rdt_sequence, sg_sim_netft_ft_sequence(self, now_us), status, counts);
    self->pending_records++;
    self->rdt_sequence++;
    self->stats.records_sent++;
    if (self->pending_records >= self->per_packet) { flush_pending(self); }
    if (self->counted && --self->remaining == 0) { end_stream(self); }
}

uint32_t sg_sim_netft_service(sg_sim_netft_t *self, uint64_t now_us, const double wrench[6])
{
    account_streaming(self, now_us);
    if (!self->streaming) { return 0; }
    if (self->faults.paused) {
        self->was_paused = 1;
        return 0;
    }
    if (self->was_paused) {  // a stalled box resumes on its grid, without a burst of the missed records
        self->was_paused = 0;
        self->next_due_us = grid_at_or_after(self, now_us);
    }
    if ((double)now_us - self->next_due_us > (double)self->cfg.max_lag_us) {
        self->stats.overruns++;
        self->next_due_us = grid_at_or_after(self, now_us);
    }
    double raw[6];
    raw_counts(self, wrench, raw);
    uint32_t n = 0;
    while (self->streaming && self->next_due_us <= (double)now_us) {
        const double late = (double)now_us - self->next_due_us;
        if (late > (double)self->stats.max_lateness_us) { self->stats.max_lateness_us = (uint32_t)late; }
        emit_record(self, now_us, raw);
        self->next_due_us += self->period_us;
        n++;
    }
    return n;
}

static void socket_send(void *ctx, const uint8_t *data, size_t len, uint32_t addr, uint16_t port)
{
    const sg_sim_netft_t *self = ctx;
    struct sockaddr_in to;
    memset(&to, 0, sizeof to);
    to.sin_family = AF_INET;
    to.sin_addr.s_addr = htonl(addr);
    to.sin_port = htons(port);
    (void)sendto(self->fd, data, len, 0, (const struct sockaddr *)&to, sizeof to);  // lost when full, like UDP
}

int sg_sim_udp_open_loopback(uint16_t *port)
{
    const int fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0) { return -1; }
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = 0;
    socklen_t alen = sizeof a;
    if (bind(fd, (const struct sockaddr *)&a, sizeof a) != 0 || getsockname(fd, (struct sockaddr *)&a, &alen) != 0 ||
        fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) | O_NONBLOCK) != 0) {
        const int e = errno;
        (void)close(fd);
        errno = e;
        return -1;
    }
    *port = ntohs(a.sin_port);
    return fd;
}

int32_t sg_sim_netft_open(sg_sim_netft_t *self)
{
    uint16_t port = 0;
    const int fd = sg_sim_udp_open_loopback(&port);
    if (fd < 0) { return -1; }
    self->fd = fd;
    self->port = port;
    self->send = socket_send;
    self->send_ctx = self;
    return 0;
}

uint32_t sg_sim_netft_receive(sg_sim_netft_t *self, uint64_t now_us, const double wrench[6])
{
    uint32_t n = 0;
    uint8_t buf[64];
    while (self->fd >= 0) {
        struct sockaddr_in from;
        socklen_t flen = sizeof from;
        const ssize_t r = recvfrom(self->fd, buf, sizeof buf, MSG_TRUNC, (struct sockaddr *)&from, &flen);
        if (r < 0) { break; }  // EAGAIN: nothing more
        n++;
        if (from.sin_family != AF_INET) { continue; }
        (void)sg_sim_netft_request(self, buf, (size_t)r > sizeof buf ? sizeof buf + 1 : (size_t)r,
                                   ntohl(from.sin_addr.s_addr), ntohs(from.sin_port), now_us, wrench);
    }
    return n;
}

void sg_sim_netft_close(sg_sim_netft_t *self)
{
    if (self->fd >= 0) { (void)close(self->fd); }
    self->fd = -1;
    self->send = NULL;
}
