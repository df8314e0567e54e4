#include "sg/proto.h"

#include <stddef.h>
#include <string.h>
#include "sg/crc.h"

#define F(st, type, count, member) {#member, type, count, (uint16_t)offsetof(st, member)}
#define COUNT(a) ((uint8_t)(sizeof(a) / sizeof((a)[0])))

static const sg_field_desc_t info_fields[] = {
    F(sg_msg_info_t, SG_FIELD_U16, 1, protocol_version), F(sg_msg_info_t, SG_FIELD_U8, 3, fw_version),
    F(sg_msg_info_t, SG_FIELD_U8, 1, board_kind), F(sg_msg_info_t, SG_FIELD_U8, 8, unique_id),
    F(sg_msg_info_t, SG_FIELD_BYTES, 16, build), F(sg_msg_info_t, SG_FIELD_U32, 1, flags),
    F(sg_msg_info_t, SG_FIELD_U16, 1, param_count),
};
static const sg_field_desc_t ping_fields[] = {F(sg_msg_ping_t, SG_FIELD_U32, 1, token)};
static const sg_field_desc_t pong_fields[] = {
    F(sg_msg_pong_t, SG_FIELD_U32, 1, token), F(sg_msg_pong_t, SG_FIELD_U32, 1, device_time_us),
};
static const sg_field_desc_t ack_fields[] = {
    F(sg_msg_ack_t, SG_FIELD_U8, 1, acked_id), F(sg_msg_ack_t, SG_FIELD_U16, 1, acked_seq),
};
static const sg_field_desc_t nack_fields[] = {
    F(sg_msg_nack_t, SG_FIELD_U8, 1, acked_id), F(sg_msg_nack_t, SG_FIELD_U16, 1, acked_seq),
    F(sg_msg_nack_t, SG_FIELD_U8, 1, reason), F(sg_msg_nack_t, SG_FIELD_U16, 1, detail),
};
static const sg_field_desc_t config_get_fields[] = {F(sg_msg_config_get_t, SG_FIELD_U16, 1, param)};
static const sg_field_desc_t config_set_fields[] = {
    F(sg_msg_config_set_t, SG_FIELD_U16, 1, param), F(sg_msg_config_set_t, SG_FIELD_F32, 1, value),
};
static const sg_field_desc_t config_value_fields[] = {
    F(sg_msg_config_value_t, SG_FIELD_U16, 1, param), F(sg_msg_config_value_t, SG_FIELD_F32, 1, value),
    F(sg_msg_config_value_t, SG_FIELD_F32, 1, min), F(sg_msg_config_value_t, SG_FIELD_F32, 1, max),
    F(sg_msg_config_value_t, SG_FIELD_U8, 1, flags), F(sg_msg_config_value_t, SG_FIELD_BYTES, 24, param_name),
};
static const sg_field_desc_t gripper_command_fields[] = {F(sg_msg_gripper_command_t, SG_FIELD_F32, 1, voltage)};
static const sg_field_desc_t gripper_telemetry_fields[] = {
    F(sg_msg_gripper_telemetry_t, SG_FIELD_U32, 1, time_us), F(sg_msg_gripper_telemetry_t, SG_FIELD_F32, 1, angle),
    F(sg_msg_gripper_telemetry_t, SG_FIELD_F32, 1, velocity), F(sg_msg_gripper_telemetry_t, SG_FIELD_F32, 1, opening),
    F(sg_msg_gripper_telemetry_t, SG_FIELD_F32, 1, voltage), F(sg_msg_gripper_telemetry_t, SG_FIELD_U8, 1, state),
    F(sg_msg_gripper_telemetry_t, SG_FIELD_U8, 1, detail), F(sg_msg_gripper_telemetry_t, SG_FIELD_U16, 1, flags),
    F(sg_msg_gripper_telemetry_t, SG_FIELD_U16, 1, last_command_seq),
    F(sg_msg_gripper_telemetry_t, SG_FIELD_U16, 1, rx_errors),
    F(sg_msg_gripper_telemetry_t, SG_FIELD_U16, 1, rx_unknown),
    F(sg_msg_gripper_telemetry_t, SG_FIELD_U16, 1, watchdog_trips),
    F(sg_msg_gripper_telemetry_t, SG_FIELD_U16, 1, tx_dropped),
};
static const sg_field_desc_t velsense_telemetry_fields[] = {
    F(sg_msg_velsense_telemetry_t, SG_FIELD_U32, 1, time_us), F(sg_msg_velsense_telemetry_t, SG_FIELD_F32, 1, dt),
    F(sg_msg_velsense_telemetry_t, SG_FIELD_F32, 3, v), F(sg_msg_velsense_telemetry_t, SG_FIELD_F32, 1, residual),
    F(sg_msg_velsense_telemetry_t, SG_FIELD_I16, 6, counts),
    F(sg_msg_velsense_telemetry_t, SG_FIELD_U8, 1, valid_mask),
    F(sg_msg_velsense_telemetry_t, SG_FIELD_U8, 1, used_mask),
    F(sg_msg_velsense_telemetry_t, SG_FIELD_I8, 1, rejected), F(sg_msg_velsense_telemetry_t, SG_FIELD_U8, 1, flags),
    F(sg_msg_velsense_telemetry_t, SG_FIELD_U16, 1, resyncs),
    F(sg_msg_velsense_telemetry_t, SG_FIELD_U16, 1, rx_errors),
};
static const sg_field_desc_t velsense_raw_fields[] = {
    F(sg_msg_velsense_raw_t, SG_FIELD_U32, 1, time_us), F(sg_msg_velsense_raw_t, SG_FIELD_F32, 6, v_raw),
    F(sg_msg_velsense_raw_t, SG_FIELD_I16, 6, counts),
};

#define MSG(id_, name_, st, fields, payload) {id_, #name_, (uint16_t)sizeof(st), payload, COUNT(fields), fields}
#define EMPTY(id_, name_) {id_, #name_, (uint16_t)sizeof(sg_msg_empty_t), 0, 0, NULL}

// payload sizes are stated, not computed, so a layout change shows up as a failing self-check test
static const sg_msg_desc_t messages[] = {
    EMPTY(SG_MSG_HELLO, hello),
    MSG(SG_MSG_INFO, info, sg_msg_info_t, info_fields, 36),
    MSG(SG_MSG_PING, ping, sg_msg_ping_t, ping_fields, 4),
    MSG(SG_MSG_PONG, pong, sg_msg_pong_t, pong_fields, 8),
    MSG(SG_MSG_ACK, ack, sg_msg_ack_t, ack_fields, 3),
    MSG(SG_MSG_NACK, nack, sg_msg_nack_t, nack_fields, 6),
    MSG(SG_MSG_CONFIG_GET, config_get, sg_msg_config_get_t, config_get_fields, 2),
    MSG(SG_MSG_CONFIG_SET, config_set, sg_msg_config_set_t, config_set_fields, 6),
    MSG(SG_MSG_CONFIG_VALUE, config_value, sg_msg_config_value_t, config_value_fields, 39),
    EMPTY(SG_MSG_CONFIG_PERSIST, config_persist),
    EMPTY(SG_MSG_CONFIG_DEFAULTS, config_defaults),
    MSG(SG_MSG_GRIPPER_COMMAND, gripper_command, sg_msg_gripper_command_t, gripper_command_fields, 4),
    EMPTY(SG_MSG_GRIPPER_ARM, gripper_arm),
    EMPTY(SG_MSG_GRIPPER_DISARM, gripper_disarm),
    EMPTY(SG_MSG_GRIPPER_HOME, gripper_home),
    EMPTY(SG_MSG_GRIPPER_ALIGN, gripper_align),
    MSG(SG_MSG_GRIPPER_TELEMETRY, gripper_telemetry, sg_msg_gripper_telemetry_t, gripper_telemetry_fields, 34),
    MSG(SG_MSG_VELSENSE_TELEMETRY, velsense_telemetry, sg_msg_velsense_telemetry_t, velsense_telemetry_fields, 44),
    MSG(SG_MSG_VELSENSE_RAW, velsense_raw, sg_msg_velsense_raw_t, velsense_raw_fields, 40),
};

const sg_msg_desc_t *sg_proto_find(uint8_t id)
{
    for (size_t i = 0; i < sizeof messages / sizeof messages[0]; i++) {
        if (messages[i].id == id) { return &messages[i]; }
    }
    return NULL;
}

uint32_t sg_proto_desc_count(void) { return (uint32_t)(sizeof messages / sizeof messages[0]); }

const sg_msg_desc_t *sg_proto_desc_at(uint32_t index)
{
    return index < sg_proto_desc_count() ? &messages[index] : NULL;
}

static size_t field_width(uint8_t type)
{
    switch (type) {
    case SG_FIELD_U8: case SG_FIELD_I8: case SG_FIELD_BYTES: return 1;
    case SG_FIELD_U16: case SG_FIELD_I16: return 2;
    default: return 4;
    }
}

/// Little-endian copy of one element between a struct member (host order) and wire bytes.
static void put_le(uint8_t *wire, const uint8_t *member, size_t width)
{
    uint32_t v = 0;
    if (width == 1) { v = member[0]; }
    else if (width == 2) { uint16_t u; memcpy(&u, member, 2); v = u; }
    else { memcpy(&v, member, 4); }
    for (size_t b = 0; b < width; b++) { wire[b] = (uint8_t)(v >> (8u * b)); }
}

static void get_le(uint8_t *member, const uint8_t *wire, size_t width)
{
    uint32_t v = 0;
    for (size_t b = 0; b < width; b++) { v |= (uint32_t)wire[b] << (8u * b); }
    if (width == 1) { member[0] = (uint8_t)v; }
    else if (width == 2) { const uint16_t u = (uint16_t)v; memcpy(member, &u, 2); }
    else { memcpy(member, &v, 4); }
}

/// COBS-encodes n bytes of src into dst (capacity cap); returns bytes written or 0 when it does not fit.
static size_t cobs_encode(const uint8_t *src, size_t n, uint8_t *dst, size_t cap)
{
    size_t code_at = 0, out = 1;
    uint8_t code = 1;
    if (cap == 0) { return 0; }
    for (size_t i = 0; i < n; i++) {
        if (src[i] == 0) {
            dst[code_at] = code;
            code_at = out++;
            code = 1;
        } else {
            if (out >= cap) { return 0; }
            dst[out++] = src[i];
            code++;
        }
        if (code == 0xFF) {
            dst[code_at] = code;
            code_at = out++;
            code = 1;
        }
        if (out > cap) { return 0; }
    }
    if (code_at >= cap) { return 0; }
    dst[code_at] = code;
    return out;
}

/// Decodes COBS in place; returns decoded length or −1 on malformed input.
static int32_t cobs_decode(uint8_t *buf, size_t n)
{
    size_t in = 0, out = 0;
    while (in < n) {
        const uint8_t code = buf[in++];
        if (code == 0) { return -1; }
        for (uint8_t k = 1; k < code; k++) {
            if (in >= n) { return -1; }
            const uint8_t b = buf[in++];
            if (b == 0) { return -1; }
            buf[out++] = b;
        }
        if (code != 0xFF && in < n) { buf[out++] = 0; }
    }
    return (int32_t)out;
}

sg_status_t sg_proto_encode(uint8_t id, uint16_t seq, const void *msg, uint8_t *out, size_t cap, size_t *len)
{
    if (out == NULL || len == NULL) { return SG_ERR_NULL; }
    *len = 0;
    const sg_msg_desc_t *d = sg_proto_find(id);
    if (d == NULL) { return SG_ERR_RANGE; }
    if (d->payload_size > 0 && msg == NULL) { return SG_ERR_NULL; }
    uint8_t raw[SG_PROTO_MAX_RAW];
    raw[0] = id;
    raw[1] = (uint8_t)seq;
    raw[2] = (uint8_t)(seq >> 8);
    size_t n = SG_PROTO_HEADER;
    const uint8_t *base = (const uint8_t *)msg;
    for (uint8_t f = 0; f < d->field_count; f++) {
        const sg_field_desc_t *fd = &d->fields[f];
        const size_t w = field_width(fd->type);
        for (uint8_t k = 0; k < fd->count; k++) {
            put_le(&raw[n], base + fd->offset + k * w, w);
            n += w;
        }
    }
    const uint16_t crc = sg_crc16(raw, n);
    raw[n++] = (uint8_t)crc;
    raw[n++] = (uint8_t)(crc >> 8);
    if (cap < 3) { return SG_ERR_RANGE; }
    out[0] = 0x00;
    const size_t enc = cobs_encode(raw, n, out + 1, cap - 2);
    if (enc == 0) { return SG_ERR_RANGE; }
    out[enc + 1] = 0x00;
    *len = enc + 2;
    return SG_OK;
}

sg_status_t sg_proto_decode(const sg_proto_frame_t *frame, void *msg, size_t msg_size)
{
    if (frame == NULL || msg == NULL) { return SG_ERR_NULL; }
    const sg_msg_desc_t *d = sg_proto_find(frame->id);
    if (d == NULL) { return SG_ERR_RANGE; }
    if (msg_size != d->struct_size || frame->payload_len != d->payload_size) { return SG_ERR_RANGE; }
    memset(msg, 0, msg_size);
    uint8_t *base = (uint8_t *)msg;
    size_t n = 0;
    for (uint8_t f = 0; f < d->field_count; f++) {
        const sg_field_desc_t *fd = &d->fields[f];
        const size_t w = field_width(fd->type);
        for (uint8_t k = 0; k < fd->count; k++) {
            get_le(base + fd->offset + k * w, &frame->payload[n], w);
            n += w;
        }
    }
    return SG_OK;
}

void sg_proto_decoder_init(sg_proto_decoder_t *self)
{
    if (self != NULL) { memset(self, 0, sizeof *self); }
}

void sg_proto_decoder_resync(sg_proto_decoder_t *self)
{
    if (self != NULL) {
        self->len = 0;
        self->overflow = 0;
    }
}

static void bump(uint32_t *counter)
{
    if (*counter < UINT32_MAX) { (*counter)++; }
}

/// Validates the buffered bytes as a frame: SG_PROTO_FRAME, SG_PROTO_REFUSED (frame id/seq/reject set) or 0.
static int32_t finish(sg_proto_decoder_t *self, sg_proto_frame_t *frame)
{
    const int32_t n = cobs_decode(self->buf, self->len);
    self->len = 0;
    if (n < 0) {
        bump(&self->cobs_errors);
        return 0;
    }
    if (n < SG_PROTO_HEADER + 2) {
        bump(&self->length_errors);
        return 0;
    }
    const size_t body = (size_t)n - 2u;
    const uint16_t crc = (uint16_t)(self->buf[body] | (self->buf[body + 1] << 8));
    if (sg_crc16(self->buf, body) != crc) {
        bump(&self->crc_errors);
        return 0;
    }
    frame->id = self->buf[0];
    frame->seq = (uint16_t)(self->buf[1] | (self->buf[2] << 8));
    frame->payload_len = 0;
    frame->reject = 0;
    const sg_msg_desc_t *d = sg_proto_find(self->buf[0]);
    if (d == NULL) {
        bump(&self->unknown_id);
        frame->reject = SG_NACK_UNKNOWN_MESSAGE;
        return SG_PROTO_REFUSED;
    }
    const size_t payload = body - SG_PROTO_HEADER;
    if (payload != d->payload_size) {
        bump(&self->length_errors);
        frame->reject = SG_NACK_BAD_LENGTH;
        return SG_PROTO_REFUSED;
    }
    frame->payload_len = (uint16_t)payload;
    memcpy(frame->payload, &self->buf[SG_PROTO_HEADER], payload);
    bump(&self->frames);
    return SG_PROTO_FRAME;
}

int32_t sg_proto_decoder_push(sg_proto_decoder_t *self, const uint8_t *data, size_t len, size_t *consumed,
                              sg_proto_frame_t *frame)
{
    if (consumed != NULL) { *consumed = 0; }
    if (self == NULL || frame == NULL || consumed == NULL || (data == NULL && len > 0)) { return 0; }
    for (size_t i = 0; i < len; i++) {
        const uint8_t b = data[i];
        if (b == 0x00) {
            int32_t got = 0;
            if (self->overflow) {
                self->overflow = 0;
                self->len = 0;
            } else if (self->len > 0) {
                got = finish(self, frame);
            }  // an empty frame (two delimiters in a row) is just idle line
            if (got) {
                *consumed = i + 1;
                return got;
            }
            continue;
        }
        if (self->overflow) { continue; }
        if (self->len >= sizeof self->buf) {
            bump(&self->oversize);
            self->overflow = 1;
            self->len = 0;
            continue;
        }
        self->buf[self->len++] = b;
    }
    *consumed = len;
    return 0;
}

uint16_t sg_proto_decoder_errors(const sg_proto_decoder_t *self)
{
    if (self == NULL) { return 0; }
    const uint64_t sum = (uint64_t)self->crc_errors + self->cobs_errors + self->length_errors + self->oversize;
    return sum > 0xFFFFu ? 0xFFFFu : (uint16_t)sum;
}
