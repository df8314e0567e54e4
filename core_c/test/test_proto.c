#include "sg_test.h"
#include "sg/crc.h"
#include "sg/params.h"
#include "sg/proto.h"

static void test_crc_check_value(void)
{
    const uint8_t s[] = "123456789";
    SG_CHECK(sg_crc16(s, 9) == 0x29B1u);
    SG_CHECK(sg_crc16_update(sg_crc16_update(0xFFFFu, s, 4), s + 4, 5) == 0x29B1u);
}

static void test_descriptor_table_is_consistent(void)
{
    for (uint32_t i = 0; i < sg_proto_desc_count(); i++) {
        const sg_msg_desc_t *d = sg_proto_desc_at(i);
        SG_CHECK(sg_proto_find(d->id) == d);
        unsigned wire = 0;
        for (uint8_t f = 0; f < d->field_count; f++) {
            const sg_field_desc_t *fd = &d->fields[f];
            const unsigned w = (fd->type == SG_FIELD_U16 || fd->type == SG_FIELD_I16) ? 2u
                             : (fd->type >= SG_FIELD_U32 && fd->type <= SG_FIELD_F32) ? 4u : 1u;
            wire += w * fd->count;
            SG_CHECK(fd->offset + w * fd->count <= d->struct_size);
        }
        SG_CHECK(wire == d->payload_size);
        SG_CHECK(d->payload_size <= SG_PROTO_MAX_PAYLOAD);
    }
    SG_CHECK(sg_proto_find(0xEE) == NULL);
}

static int decode_stream(sg_proto_decoder_t *dec, const uint8_t *bytes, size_t n, sg_proto_frame_t *frames, int max)
{
    int got = 0;
    size_t pos = 0;
    while (pos < n && got < max) {
        size_t used = 0;
        if (sg_proto_decoder_push(dec, bytes + pos, n - pos, &used, &frames[got]) == SG_PROTO_FRAME) { got++; }
        pos += used;
    }
    return got;
}

static void test_round_trip_telemetry(void)
{
    sg_msg_velsense_telemetry_t t;
    memset(&t, 0, sizeof t);
    t.time_us = 0xDEADBEEFu;
    t.dt = 1.0f / 120.0f;
    t.v[0] = 0.02f;
    t.v[1] = -0.0f;
    t.v[2] = -1.5f;
    t.residual = 0.25f;
    for (int i = 0; i < 6; i++) { t.counts[i] = (int16_t)(i * 1000 - 3000); }
    t.valid_mask = 5;
    t.used_mask = 5;
    t.rejected = -1;
    t.resyncs = 65535;
    uint8_t buf[SG_PROTO_MAX_ENCODED];
    size_t n = 0;
    SG_CHECK(sg_proto_encode(SG_MSG_VELSENSE_TELEMETRY, 0xABCDu, &t, buf, sizeof buf, &n) == SG_OK);
    SG_CHECK(n <= SG_PROTO_MAX_ENCODED && buf[0] == 0 && buf[n - 1] == 0);
    for (size_t i = 1; i + 1 < n; i++) { SG_CHECK(buf[i] != 0); }
    sg_proto_decoder_t dec;
    sg_proto_decoder_init(&dec);
    sg_proto_frame_t f[2];
    SG_CHECK(decode_stream(&dec, buf, n, f, 2) == 1);
    SG_CHECK(f[0].id == SG_MSG_VELSENSE_TELEMETRY && f[0].seq == 0xABCDu);
    sg_msg_velsense_telemetry_t back;
    SG_CHECK(sg_proto_decode(&f[0], &back, sizeof back) == SG_OK);
    SG_CHECK(back.time_us == t.time_us && back.v[2] == t.v[2] && back.counts[0] == -3000 && back.rejected == -1);
    SG_CHECK(back.resyncs == 65535 && back.dt == t.dt);
    SG_CHECK(sg_proto_decode(&f[0], &back, sizeof back - 1) == SG_ERR_RANGE);
    // little-endian on the wire whatever the host: the sequence follows the id
    SG_CHECK(sg_proto_encode(SG_MSG_HELLO, 0x0201u, NULL, buf, sizeof buf, &n) == SG_OK);
    SG_CHECK(n == 8 && buf[2] == SG_MSG_HELLO && buf[3] == 0x01 && buf[4] == 0x02);
    SG_CHECK(sg_proto_encode(SG_MSG_HELLO, 0, NULL, buf, 4, &n) == SG_ERR_RANGE);
    SG_CHECK(sg_proto_encode(0xEE, 0, NULL, buf, sizeof buf, &n) == SG_ERR_RANGE);
}

static void test_corruption_is_counted_never_delivered(void)
{
    const sg_msg_gripper_command_t cmd = {.voltage = -3.5f};
    uint8_t good[SG_PROTO_MAX_ENCODED];
    size_t n = 0;
    SG_CHECK(sg_proto_encode(SG_MSG_GRIPPER_COMMAND, 7, &cmd, good, sizeof good, &n) == SG_OK);
    sg_proto_decoder_t dec;
    sg_proto_decoder_init(&dec);
    sg_proto_frame_t f[4];
    unsigned delivered_bad = 0;
    // every single-bit flip of every byte between the delimiters is caught (CRC-16 detects all 1-bit errors)
    for (size_t i = 1; i + 1 < n; i++) {
        for (unsigned bit = 0; bit < 8; bit++) {
            uint8_t bad[SG_PROTO_MAX_ENCODED];
            memcpy(bad, good, n);
            bad[i] ^= (uint8_t)(1u << bit);
            const int got = decode_stream(&dec, bad, n, f, 4);
            if (got > 0) { delivered_bad++; }
        }
    }
    SG_CHECK(delivered_bad == 0);
    SG_CHECK(dec.frames == 0);
    SG_CHECK(dec.crc_errors + dec.cobs_errors + dec.length_errors + dec.unknown_id > 0);
    // after garbage, the next good frame is delivered
    SG_CHECK(decode_stream(&dec, good, n, f, 4) == 1);
    sg_msg_gripper_command_t back;
    SG_CHECK(sg_proto_decode(&f[0], &back, sizeof back) == SG_OK && back.voltage == -3.5f);

    // oversize: a long run without delimiter is dropped up to the next 0x00
    uint8_t flood[300];
    memset(flood, 0x41, sizeof flood);
    const uint32_t before = dec.oversize;
    SG_CHECK(decode_stream(&dec, flood, sizeof flood, f, 4) == 0);
    SG_CHECK(dec.oversize == before + 1);
    SG_CHECK(decode_stream(&dec, good, n, f, 4) == 1);  // its leading delimiter ends the discarding
    SG_CHECK(sg_proto_decoder_errors(&dec) > 0);
}

static void test_wrong_length_for_id(void)
{
    // a HELLO frame whose id says PING (needs 4 payload bytes): valid CRC, wrong length
    uint8_t raw[5] = {SG_MSG_PING, 1, 0, 0, 0};
    const uint16_t crc = sg_crc16(raw, 3);
    raw[3] = (uint8_t)crc;
    raw[4] = (uint8_t)(crc >> 8);
    // hand-made COBS: no zero bytes in raw except seq high byte
    const uint8_t enc[] = {3, raw[0], raw[1], 3, raw[3], raw[4], 0};
    sg_proto_decoder_t dec;
    sg_proto_decoder_init(&dec);
    sg_proto_frame_t f[1];
    SG_CHECK(raw[3] != 0 && raw[4] != 0);  // the hand-made COBS above assumes a CRC without zero bytes
    size_t used = 0;
    // intact but unusable: handed back as refused, with what the receiver needs for its NACK
    SG_CHECK(sg_proto_decoder_push(&dec, enc, sizeof enc, &used, &f[0]) == SG_PROTO_REFUSED);
    SG_CHECK(f[0].id == SG_MSG_PING && f[0].seq == 1 && f[0].reject == SG_NACK_BAD_LENGTH);
    SG_CHECK(dec.length_errors == 1 && dec.crc_errors == 0 && dec.frames == 0);
    // an unknown id likewise
    uint8_t unk[5] = {0xEE, 2, 1, 0, 0};
    const uint16_t c2 = sg_crc16(unk, 3);
    unk[3] = (uint8_t)c2;
    unk[4] = (uint8_t)(c2 >> 8);
    SG_CHECK(unk[3] != 0 && unk[4] != 0);
    const uint8_t enc2[] = {0, 6, unk[0], unk[1], unk[2], unk[3], unk[4], 0};
    SG_CHECK(sg_proto_decoder_push(&dec, enc2, sizeof enc2, &used, &f[0]) == SG_PROTO_REFUSED);
    SG_CHECK(f[0].id == 0xEE && f[0].seq == 0x0102 && f[0].reject == SG_NACK_UNKNOWN_MESSAGE);
    SG_CHECK(dec.unknown_id == 1);
}

/* ---- parameters and their flash record ---- */

typedef struct {
    uint8_t data[512];
    int32_t len;
    int fail;
} mem_store_t;

static int32_t store_read(void *user, uint32_t key, uint8_t *data, size_t cap)
{
    mem_store_t *m = user;
    (void)key;
    if (m->len < 0 || (size_t)m->len > cap) { return -1; }
    memcpy(data, m->data, (size_t)m->len);
    return m->len;
}

static int32_t store_write(void *user, uint32_t key, const uint8_t *data, size_t len)
{
    mem_store_t *m = user;
    (void)key;
    if (m->fail || len > sizeof m->data) { return -1; }
    memcpy(m->data, data, len);
    m->len = (int32_t)len;
    return 0;
}

static void test_params_persist_and_corruption(void)
{
    static const sg_param_desc_t table[] = {
        {"gain", 0.0f, 10.0f, 2.0f, 0},
        {"count", 1.0f, 100.0f, 5.0f, SG_PARAM_INTEGER},
        {"measured", 0.0f, 1.0f, 0.0f, SG_PARAM_READ_ONLY | SG_PARAM_VOLATILE},
    };
    mem_store_t mem = {.len = -1};
    sg_hal_t hal;
    memset(&hal, 0, sizeof hal);
    hal.user = &mem;
    hal.storage_read = store_read;
    hal.storage_write = store_write;
    sg_params_t p;
    SG_CHECK(sg_params_init(&p, table, 3, 1u, 1u) == SG_OK);
    SG_CHECK(sg_params_load(&p, &hal) == SG_ERR_RANGE);  // nothing stored yet: defaults
    SG_CHECK(sg_params_get(&p, 0) == 2.0f);
    SG_CHECK(sg_params_set(&p, 0, 11.0f, 0) == SG_NACK_OUT_OF_RANGE);
    SG_CHECK(sg_params_set(&p, 0, NAN, 0) == SG_NACK_NOT_FINITE);
    SG_CHECK(sg_params_set(&p, 1, 2.5f, 0) == SG_NACK_OUT_OF_RANGE);
    SG_CHECK(sg_params_set(&p, 2, 0.5f, 0) == SG_NACK_READ_ONLY);
    SG_CHECK(sg_params_set(&p, 9, 0.5f, 0) == SG_NACK_UNKNOWN_PARAM);
    SG_CHECK(sg_params_get(&p, 0) == 2.0f);  // refused writes leave the value
    SG_CHECK(sg_params_set(&p, 0, 7.25f, 0) == 0);
    SG_CHECK(sg_params_set(&p, 1, 42.0f, 0) == 0);
    SG_CHECK(sg_params_set(&p, 2, 0.5f, 1) == 0);
    SG_CHECK(sg_params_save(&p, &hal) == SG_OK);

    sg_params_t q;
    SG_CHECK(sg_params_init(&q, table, 3, 1u, 1u) == SG_OK);
    SG_CHECK(sg_params_load(&q, &hal) == SG_OK);
    SG_CHECK(sg_params_get(&q, 0) == 7.25f && sg_params_get(&q, 1) == 42.0f);
    SG_CHECK(sg_params_get(&q, 2) == 0.0f);  // volatile values are not restored

    // any flipped bit in the record → defaults
    for (int32_t i = 0; i < mem.len; i++) {
        mem.data[i] ^= 0x10;
        SG_CHECK(sg_params_load(&q, &hal) == SG_ERR_RANGE);
        SG_CHECK(sg_params_get(&q, 0) == 2.0f);
        mem.data[i] ^= 0x10;
    }
    // a table with another layout (renamed parameter) does not read the record
    static const sg_param_desc_t renamed[] = {
        {"gain2", 0.0f, 10.0f, 2.0f, 0}, {"count", 1.0f, 100.0f, 5.0f, SG_PARAM_INTEGER},
        {"measured", 0.0f, 1.0f, 0.0f, SG_PARAM_READ_ONLY | SG_PARAM_VOLATILE},
    };
    SG_CHECK(sg_params_init(&q, renamed, 3, 1u, 1u) == SG_OK);
    SG_CHECK(sg_params_load(&q, &hal) == SG_ERR_RANGE);
    // a lowered limit (hard limit of the board) rejects a stored value beyond it
    SG_CHECK(sg_params_init(&q, table, 3, 1u, 1u) == SG_OK);
    sg_params_limit_max(&q, 0, 5.0f);
    SG_CHECK(sg_params_load(&q, &hal) == SG_ERR_RANGE);
    SG_CHECK(sg_params_set(&q, 0, 6.0f, 0) == SG_NACK_OUT_OF_RANGE);
    mem.fail = 1;
    SG_CHECK(sg_params_save(&p, &hal) == SG_ERR_STATE);
}

static void test_resync_drops_a_partial_frame_and_keeps_counts(void)
{
    const sg_msg_gripper_command_t cmd = {.voltage = 2.0f};
    uint8_t good[SG_PROTO_MAX_ENCODED];
    size_t n = 0;
    SG_CHECK(sg_proto_encode(SG_MSG_GRIPPER_COMMAND, 9, &cmd, good, sizeof good, &n) == SG_OK);
    sg_proto_decoder_t dec;
    sg_proto_decoder_init(&dec);
    sg_proto_frame_t f[2];
    SG_CHECK(decode_stream(&dec, good, n, f, 2) == 1 && dec.frames == 1);
    // without a resync, a frame split in two is put back together
    SG_CHECK(decode_stream(&dec, good, 5, f, 2) == 0);
    SG_CHECK(decode_stream(&dec, good + 5, n - 5, f, 2) == 1 && dec.frames == 2);
    // with one between the halves (the cable was out), the second half alone is not a frame
    SG_CHECK(decode_stream(&dec, good, 5, f, 2) == 0);
    sg_proto_decoder_resync(&dec);
    SG_CHECK(dec.len == 0 && dec.frames == 2);  // the counters stay
    SG_CHECK(decode_stream(&dec, good + 5, n - 5, f, 2) == 0 && dec.frames == 2);
    SG_CHECK(decode_stream(&dec, good, n, f, 2) == 1 && dec.frames == 3);
}

int main(void)
{
    test_crc_check_value();
    test_descriptor_table_is_consistent();
    test_round_trip_telemetry();
    test_corruption_is_counted_never_delivered();
    test_wrong_length_for_id();
    test_resync_drops_a_partial_frame_and_keeps_counts();
    test_params_persist_and_corruption();
    return sg_test_finish();
}
