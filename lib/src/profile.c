/* rangeslam — binary parameter profiles: encode, check, apply (all or nothing). */
#include "rangeslam/rs_profile.h"

#include <string.h>

#include "rangeslam/rs_crc32.h"

static const rs_sensor_name_t k_sensors[] = {
    {RS_SENSOR_SIM_LIDAR, "sim_lidar"},   {RS_SENSOR_LD06, "ld06"},
    {RS_SENSOR_LD19, "ld19"},             {RS_SENSOR_RPLIDAR_A1, "rplidar_a1"},
    {RS_SENSOR_RPLIDAR_C1, "rplidar_c1"}, {RS_SENSOR_YDLIDAR_X4, "ydlidar_x4"},
    {RS_SENSOR_URG_04LX, "urg_04lx"},     {RS_SENSOR_LDS01, "lds01"},
    {RS_SENSOR_TF03_CAN, "tf03_can"},     {RS_SENSOR_PICO_FLEXX, "pico_flexx"},
    {RS_SENSOR_VL53L5CX, "vl53l5cx"},
};

/* Duplicate detection keeps one bit per key on the stack. */
#define MAX_KEYS 256u

const rs_sensor_name_t *rs_profile_sensors(uint32_t *count)
{
    if (count != NULL) {
        *count = (uint32_t)(sizeof k_sensors / sizeof k_sensors[0]);
    }
    return k_sensors;
}

static void put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static void put_u32(uint8_t *p, uint32_t v)
{
    put_u16(p, (uint16_t)v);
    put_u16(p + 2, (uint16_t)(v >> 16));
}

static uint16_t get_u16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

static uint32_t get_u32(const uint8_t *p) { return (uint32_t)get_u16(p) | ((uint32_t)get_u16(p + 2) << 16); }

uint32_t rs_profile_max_encoded_bytes(void)
{
    uint32_t n = 0;
    (void)rs_config_keys(&n);
    return RS_PROFILE_HEADER_BYTES + n * (RS_PROFILE_TLV_HEADER_BYTES + 4u) + RS_PROFILE_CRC_BYTES;
}

int32_t rs_profile_seq_newer(uint32_t a, uint32_t b)
{
    uint32_t d = a - b;
    return d != 0u && d < 0x80000000u;
}

static uint32_t field_bits(const rs_config_t *cfg, const rs_config_key_t *key)
{
    uint32_t bits;
    memcpy(&bits, (const uint8_t *)cfg + key->offset, sizeof bits);
    return bits;
}

rs_status_t rs_profile_encode(const rs_config_t *cfg, uint32_t sensor_id, uint32_t seq, uint16_t flags,
                              uint8_t *buf, size_t cap)
{
    RS_VERIFY(cfg != NULL && buf != NULL && sensor_id != RS_PROFILE_ANY_SENSOR, RS_ERR_INVALID_ARG);
    RS_VERIFY((flags & ~RS_PROFILE_FLAG_ALL_KEYS) == 0u, RS_ERR_INVALID_ARG);
    RS_VERIFY(rs_config_validate(cfg, NULL) == RS_OK, RS_ERR_BAD_CONFIG);
    rs_config_t defaults;
    rs_config_default(&defaults);
    uint32_t nkeys = 0;
    const rs_config_key_t *keys = rs_config_keys(&nkeys);

    size_t pos = RS_PROFILE_HEADER_BYTES;
    RS_VERIFY(cap >= pos + RS_PROFILE_CRC_BYTES, RS_ERR_CAPACITY);
    for (uint32_t i = 0; i < nkeys; ++i) {
        uint32_t bits = field_bits(cfg, &keys[i]);
        if ((flags & RS_PROFILE_FLAG_ALL_KEYS) == 0u && bits == field_bits(&defaults, &keys[i])) {
            continue;
        }
        RS_VERIFY(cap - pos >= RS_PROFILE_TLV_HEADER_BYTES + 4u + RS_PROFILE_CRC_BYTES, RS_ERR_CAPACITY);
        put_u16(buf + pos, keys[i].id);
        buf[pos + 2] = (uint8_t)keys[i].type;
        buf[pos + 3] = 4u;
        put_u32(buf + pos + 4, bits);
        pos += RS_PROFILE_TLV_HEADER_BYTES + 4u;
    }
    size_t payload = pos - RS_PROFILE_HEADER_BYTES;
    put_u32(buf, RS_PROFILE_MAGIC);
    buf[4] = (uint8_t)RS_PROFILE_VERSION_MAJOR;
    buf[5] = (uint8_t)RS_PROFILE_VERSION_MINOR;
    put_u16(buf + 6, (uint16_t)RS_PROFILE_HEADER_BYTES);
    put_u32(buf + 8, sensor_id);
    put_u32(buf + 12, seq);
    put_u16(buf + 16, (uint16_t)payload);
    put_u16(buf + 18, flags);
    put_u32(buf + pos, rs_crc32(0, buf, pos));
    return (rs_status_t)(pos + RS_PROFILE_CRC_BYTES);
}

rs_status_t rs_profile_check(const uint8_t *buf, size_t len, rs_profile_header_t *hdr)
{
    RS_VERIFY(buf != NULL || len == 0u, RS_ERR_INVALID_ARG);
    rs_profile_header_t h;
    memset(&h, 0, sizeof h);
    if (hdr != NULL) {
        *hdr = h;
    }
    /* magic and version sit at the same offsets in every version, so check them first. */
    RS_VERIFY(len >= 8u, RS_ERR_TRUNCATED);
    RS_VERIFY(get_u32(buf) == RS_PROFILE_MAGIC, RS_ERR_PARSE);
    h.version_major = buf[4];
    h.version_minor = buf[5];
    h.header_bytes = get_u16(buf + 6);
    if (hdr != NULL) {
        *hdr = h;
    }
    RS_VERIFY(h.version_major == RS_PROFILE_VERSION_MAJOR, RS_ERR_VERSION);
    RS_VERIFY(h.header_bytes >= RS_PROFILE_HEADER_BYTES, RS_ERR_PARSE);
    RS_VERIFY(len >= RS_PROFILE_HEADER_BYTES, RS_ERR_TRUNCATED);
    h.sensor_id = get_u32(buf + 8);
    h.seq = get_u32(buf + 12);
    h.payload_bytes = get_u16(buf + 16);
    h.flags = get_u16(buf + 18);
    h.total_bytes = (uint32_t)h.header_bytes + h.payload_bytes + RS_PROFILE_CRC_BYTES;
    if (hdr != NULL) {
        *hdr = h;
    }
    RS_VERIFY(len >= h.total_bytes, RS_ERR_TRUNCATED);
    size_t body = h.total_bytes - RS_PROFILE_CRC_BYTES;
    h.crc32 = get_u32(buf + body);
    if (hdr != NULL) {
        *hdr = h;
    }
    RS_VERIFY(rs_crc32(0, buf, body) == h.crc32, RS_ERR_CRC);
    return (rs_status_t)h.total_bytes;
}

static rs_status_t refuse(rs_profile_info_t *info, rs_status_t err, uint16_t id, const char *name)
{
    info->bad_key_id = id;
    info->bad_key = name;
    return err;
}

rs_status_t rs_profile_apply(const uint8_t *buf, size_t len, uint32_t expected_sensor, rs_config_t *cfg,
                             rs_profile_info_t *info)
{
    rs_profile_info_t local;
    rs_profile_info_t *inf = info != NULL ? info : &local;
    memset(inf, 0, sizeof *inf);
    RS_VERIFY(cfg != NULL, RS_ERR_INVALID_ARG);
    rs_status_t st = rs_profile_check(buf, len, &inf->header);
    if (st < 0) {
        return st;
    }
    const rs_profile_header_t *h = &inf->header;
    RS_VERIFY(expected_sensor == RS_PROFILE_ANY_SENSOR || h->sensor_id == expected_sensor,
              RS_ERR_WRONG_SENSOR);

    uint32_t nkeys = 0;
    const rs_config_key_t *keys = rs_config_keys(&nkeys);
    RS_ASSERT(nkeys <= MAX_KEYS);
    uint32_t seen[MAX_KEYS / 32u];
    memset(seen, 0, sizeof seen);

    rs_config_t work = *cfg;
    const uint8_t *p = buf + h->header_bytes;
    const uint8_t *end = p + h->payload_bytes;
    while (p < end) {
        RS_VERIFY(end - p >= (ptrdiff_t)RS_PROFILE_TLV_HEADER_BYTES, refuse(inf, RS_ERR_PARSE, 0, NULL));
        uint16_t tag = get_u16(p);
        uint8_t type = p[2];
        uint8_t vlen = p[3];
        p += RS_PROFILE_TLV_HEADER_BYTES;
        RS_VERIFY(end - p >= (ptrdiff_t)vlen, refuse(inf, RS_ERR_PARSE, tag, NULL));
        const rs_config_key_t *key = rs_config_find_id(tag);
        if (key == NULL) {
            inf->fields_skipped++;
            p += vlen;
            continue;
        }
        uint32_t idx = (uint32_t)(key - keys);
        RS_VERIFY((seen[idx / 32u] & (1u << (idx % 32u))) == 0u, refuse(inf, RS_ERR_PARSE, tag, key->name));
        seen[idx / 32u] |= 1u << (idx % 32u);
        RS_VERIFY(type == (uint8_t)key->type && vlen == 4u, refuse(inf, RS_ERR_PARSE, tag, key->name));
        uint32_t bits = get_u32(p);
        p += vlen;
        double value;
        if (key->type == RS_CONFIG_F32) {
            float f;
            memcpy(&f, &bits, sizeof f);
            value = (double)f;
        } else {
            value = (double)bits;
        }
        /* rs_config_set holds the one definition of "within bounds". */
        RS_VERIFY(rs_config_set(&work, key->name, value) == RS_OK,
                  refuse(inf, RS_ERR_BAD_CONFIG, tag, key->name));
        inf->fields_applied++;
    }
    const char *bad = NULL;
    if (rs_config_validate(&work, &bad) != RS_OK) {
        const rs_config_key_t *key = rs_config_find(bad);
        return refuse(inf, RS_ERR_BAD_CONFIG, key != NULL ? key->id : 0u, bad);
    }
    *cfg = work;
    return (rs_status_t)inf->fields_applied;
}
