/*
 * rangeslam — the binary parameter profile: the exact bytes pushed over the profile link and
 * stored in the device's A/B slots.
 *
 * Layout, little-endian (docs/profiles.md):
 *   off size field
 *     0    4 magic 0x46505352 ("RSPF")
 *     4    1 format version major (a decoder refuses a major it does not know)
 *     5    1 format version minor (newer minors only append; older decoders accept them)
 *     6    2 header_bytes (20 in 1.0; a decoder skips what it does not know)
 *     8    4 sensor id (RS_SENSOR_*; the profile only applies to that sensor)
 *    12    4 sequence number (newer = larger in serial-number arithmetic, RFC 1982)
 *    16    2 payload_bytes (the TLV fields)
 *    18    2 flags (RS_PROFILE_FLAG_*)
 *    20    n TLV fields: u16 tag = rs_config_key_t.id, u8 type (rs_config_type_t), u8 len, value
 *  20+n    4 CRC-32 (rs_crc32) of every byte before it
 *
 * A profile is a delta against rs_config_default(): by default only fields whose value differs
 * from the default are written (a tuned profile is ~100-200 bytes, not ~570), so the config a
 * profile describes never depends on what the device ran before. Apply it onto a default
 * config to get that config. RS_PROFILE_FLAG_ALL_KEYS writes every key (for archiving).
 */
#ifndef RANGESLAM_RS_PROFILE_H
#define RANGESLAM_RS_PROFILE_H

#include "rs_config.h"
#include "rs_types.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RS_PROFILE_MAGIC 0x46505352u
#define RS_PROFILE_VERSION_MAJOR 1u
#define RS_PROFILE_VERSION_MINOR 0u
#define RS_PROFILE_HEADER_BYTES 20u
#define RS_PROFILE_TLV_HEADER_BYTES 4u
#define RS_PROFILE_CRC_BYTES 4u
/* Largest profile any rangeslam component accepts (link staging buffer, store slot). */
#define RS_PROFILE_MAX_BYTES 1024u

#define RS_PROFILE_FLAG_ALL_KEYS 0x0001u /* every key written, not only those off default */

/* Decode-side wildcard: accept a profile for any sensor (host tools only, never a device). */
#define RS_PROFILE_ANY_SENSOR 0u

/* Sensor ids: vendor << 16 | model. Stable forever, like config key ids; only append. */
#define RS_SENSOR_ID(vendor, model) (((uint32_t)(vendor) << 16) | (uint32_t)(model))
#define RS_SENSOR_SIM_LIDAR RS_SENSOR_ID(0x0001, 0x0001)  /* the simulated LiDAR of host_sim */
#define RS_SENSOR_LD06 RS_SENSOR_ID(0x0002, 0x0006)       /* LDROBOT LD06 */
#define RS_SENSOR_LD19 RS_SENSOR_ID(0x0002, 0x0013)       /* LDROBOT LD19 / STL-19P */
#define RS_SENSOR_RPLIDAR_A1 RS_SENSOR_ID(0x0003, 0x00A1) /* Slamtec RPLIDAR A1 */
#define RS_SENSOR_RPLIDAR_C1 RS_SENSOR_ID(0x0003, 0x00C1) /* Slamtec RPLIDAR C1 */
#define RS_SENSOR_YDLIDAR_X4 RS_SENSOR_ID(0x0004, 0x0004) /* YDLIDAR X4 */
#define RS_SENSOR_URG_04LX RS_SENSOR_ID(0x0005, 0x0004)   /* Hokuyo URG-04LX (SCIP 2.0) */
#define RS_SENSOR_LDS01 RS_SENSOR_ID(0x0006, 0x0001)      /* ROBOTIS LDS-01 */
#define RS_SENSOR_TF03_CAN RS_SENSOR_ID(0x0007, 0x0003)   /* Benewake TF03 (CAN) */
#define RS_SENSOR_PICO_FLEXX RS_SENSOR_ID(0x0008, 0x0001) /* pmd pico flexx iToF */
#define RS_SENSOR_VL53L5CX RS_SENSOR_ID(0x0009, 0x0005)   /* ST VL53L5CX multizone ToF */

typedef struct rs_sensor_name {
    uint32_t id;
    const char *name; /* lower-case short name, as used in YAML profiles */
} rs_sensor_name_t;

/* The sensor table (static, *count entries, sorted by id). Never NULL. */
const rs_sensor_name_t *rs_profile_sensors(uint32_t *count);

/* What rs_profile_check found in a profile's framing. */
typedef struct rs_profile_header {
    uint8_t version_major;
    uint8_t version_minor;
    uint16_t header_bytes;
    uint32_t sensor_id;
    uint32_t seq;
    uint16_t payload_bytes;
    uint16_t flags;
    uint32_t crc32;       /* the stored trailer (equal to the computed CRC when valid) */
    uint32_t total_bytes; /* header + payload + CRC: bytes after these are not part of it */
} rs_profile_header_t;

/* What rs_profile_apply did, for diagnostics and link NACK details. */
typedef struct rs_profile_info {
    rs_profile_header_t header;
    uint32_t fields_applied;
    uint32_t fields_skipped; /* unknown tags, skipped for forward compatibility */
    uint16_t bad_key_id;     /* the refused field's tag, 0 when none or not field-specific */
    const char *bad_key;     /* its name (static) when known, else NULL */
} rs_profile_info_t;

/* Worst-case encoded size for the schema of this build (all keys). O(1). */
uint32_t rs_profile_max_encoded_bytes(void);

/* Serial-number comparison of sequence numbers (RFC 1982, 32 bits): 1 when a is newer than b,
 * i.e. (a - b) mod 2^32 is in [1, 2^31). O(1). */
int32_t rs_profile_seq_newer(uint32_t a, uint32_t b);

/* Encodes cfg into buf. BORROWS cfg and buf for the call; FILLS buf[0 .. return).
 * flags: 0 (only fields off default) or RS_PROFILE_FLAG_ALL_KEYS.
 * Returns the number of bytes written, or
 *   RS_ERR_INVALID_ARG  NULL pointer, sensor_id 0 or an unknown flag
 *   RS_ERR_BAD_CONFIG   cfg fails rs_config_validate (a device would refuse it anyway)
 *   RS_ERR_CAPACITY     cap is too small (rs_profile_max_encoded_bytes() always suffices)
 * O(number of keys). */
rs_status_t rs_profile_encode(const rs_config_t *cfg, uint32_t sensor_id, uint32_t seq, uint16_t flags,
                              uint8_t *buf, size_t cap);

/* Checks framing and CRC only (not the sensor, not the fields). BORROWS buf; FILLS *hdr when not
 * NULL (also on RS_ERR_CRC, so the caller can report what was received). Trailing bytes after
 * total_bytes are ignored (a flash slot is larger than its record). Returns total_bytes, or
 *   RS_ERR_TRUNCATED  len is shorter than the fixed header or than the declared lengths
 *   RS_ERR_PARSE      bad magic or header_bytes smaller than 1.0's header
 *   RS_ERR_VERSION    an unknown major version
 *   RS_ERR_CRC        the CRC-32 does not match
 * O(len). */
rs_status_t rs_profile_check(const uint8_t *buf, size_t len, rs_profile_header_t *hdr);

/* Checks and applies a profile onto *cfg, all or nothing: fields are decoded into a copy, the
 * copy is validated (bounds and cross-field rules), and only then written back. On any error
 * *cfg is untouched. To get the config a profile describes, pass cfg = rs_config_default().
 * BORROWS buf and cfg for the call; FILLS *info when not NULL.
 * expected_sensor: the device's sensor id (RS_PROFILE_ANY_SENSOR on host tools only).
 * Returns the number of fields applied, or rs_profile_check's errors, or
 *   RS_ERR_WRONG_SENSOR  the profile names another sensor
 *   RS_ERR_PARSE         a TLV runs past the payload, a known tag has the wrong type or length,
 *                        or a tag appears twice (info->bad_key_id names it)
 *   RS_ERR_BAD_CONFIG    a value outside its key's bounds, a fraction for an integer key, or a
 *                        cross-field rule (info->bad_key_id / bad_key name it)
 * Stack: one rs_config_t. O(len + keys * fields). */
rs_status_t rs_profile_apply(const uint8_t *buf, size_t len, uint32_t expected_sensor, rs_config_t *cfg,
                             rs_profile_info_t *info);

#ifdef __cplusplus
}
#endif

#endif /* RANGESLAM_RS_PROFILE_H */
