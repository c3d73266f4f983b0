/* Checksums and the scan buffer shared by every parser. OS-free. */
#include "rsdrv/rs_drv.h"

#include <math.h>

#include "crc_tables.h"

uint8_t rs_crc8_ld06(const uint8_t *data, size_t len)
{
    uint8_t crc = 0;
    for (size_t i = 0; i < len; i++) {
        crc = rs_crc8_4d_table[(uint8_t)(crc ^ data[i])];
    }
    return crc;
}

uint32_t rs_crc32_update(uint32_t crc, const uint8_t *data, size_t len)
{
    crc = ~crc;
    /* Slice-by-8: the iToF stream runs megabytes per second through this. */
    while (len >= 8) {
        uint32_t a = crc ^ rs_le32(data);
        uint32_t b = rs_le32(data + 4);
        crc = rs_crc32_table[7][a & 0xFF] ^ rs_crc32_table[6][(a >> 8) & 0xFF] ^
              rs_crc32_table[5][(a >> 16) & 0xFF] ^ rs_crc32_table[4][a >> 24] ^
              rs_crc32_table[3][b & 0xFF] ^ rs_crc32_table[2][(b >> 8) & 0xFF] ^
              rs_crc32_table[1][(b >> 16) & 0xFF] ^ rs_crc32_table[0][b >> 24];
        data += 8;
        len -= 8;
    }
    while (len--) {
        crc = (crc >> 8) ^ rs_crc32_table[0][(crc ^ *data++) & 0xFF];
    }
    return ~crc;
}

uint16_t rs_crc16_ccitt_update(uint16_t crc, const uint8_t *data, size_t len)
{
    for (size_t i = 0; i < len; i++) {
        crc = (uint16_t)((crc << 8) ^ rs_crc16_1021_table[((crc >> 8) ^ data[i]) & 0xFF]);
    }
    return crc;
}

void rs_scan_buf_view(const rs_scan_buf_t *buf, int has_amplitude, rs_scan_t *scan)
{
    uint32_t n = buf->num_beams;
    scan->stamp_us = buf->stamp_us;
    scan->num_beams = n;
    scan->range_m = buf->range_m;
    scan->angle_rad = buf->angle_rad;
    scan->amplitude = has_amplitude ? buf->amplitude : NULL;
    scan->max_range_m = 0.0f; /* the protocols encode no return as 0 */
    scan->angle_min_rad = n ? buf->angle_rad[0] : 0.0f;
    scan->angle_increment_rad = n > 1 ? (buf->angle_rad[n - 1] - buf->angle_rad[0]) / (float)(n - 1) : 0.0f;
}

rs_status_t rs_scan_buf_push(rs_scan_buf_t *buf, float angle_rad, float range_m,
                             float amplitude, rs_parser_stats_t *stats)
{
    if (buf->num_beams >= RS_DRV_MAX_BEAMS) {
        stats->points_overflow++;
        return RS_ERR_CAPACITY;
    }
    buf->angle_rad[buf->num_beams] = angle_rad;
    buf->range_m[buf->num_beams] = range_m;
    buf->amplitude[buf->num_beams] = amplitude;
    buf->num_beams++;
    return RS_OK;
}

float rs_wrap_2pi(float angle_rad)
{
    const float two_pi = (float)(2.0 * RS_PI);
    if (!isfinite(angle_rad)) {
        return 0.0f;
    }
    float a = fmodf(angle_rad, two_pi);
    if (a < 0.0f) {
        a += two_pi;
    }
    if (a >= two_pi) {
        a -= two_pi;
    }
    return a;
}

float rs_scan_lookup(const rs_scan_t *scan, float angle_rad, float tol_rad, float *amplitude)
{
    const float two_pi = (float)(2.0 * RS_PI);
    float best_d = tol_rad;
    float best_r = 0.0f;
    float best_a = 0.0f;
    float target = rs_wrap_2pi(angle_rad);
    for (uint32_t i = 0; i < scan->num_beams; i++) {
        float a = scan->angle_rad ? scan->angle_rad[i]
                                  : scan->angle_min_rad + (float)i * scan->angle_increment_rad;
        float d = rs_wrap_2pi(a) - target;
        if (d < 0.0f) {
            d = -d;
        }
        if (d > (float)RS_PI) {
            d = two_pi - d;
        }
        if (d <= best_d) {
            best_d = d;
            best_r = scan->range_m[i];
            best_a = scan->amplitude ? scan->amplitude[i] : 0.0f;
        }
    }
    if (amplitude) {
        *amplitude = best_a;
    }
    return best_r;
}
