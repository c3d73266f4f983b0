/*
 * rangeslam — basic types shared by the core, the drivers and the host tools.
 *
 * Units are in the names: _m metres, _rad radians, _us microseconds, _lsb raw sensor counts.
 * Every function in rangeslam returns rs_status_t: 0 or a positive count on success, a negative
 * RS_ERR_* on failure. Per-point problems never fail a call: they are dropped and counted.
 */
#ifndef RANGESLAM_RS_TYPES_H
#define RANGESLAM_RS_TYPES_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef int32_t rs_status_t;

/* Negative so that one return value can carry either a count or an error (as in littlefs). */
enum rs_error {
    RS_OK = 0,
    RS_ERR_INVALID_ARG = -1,   /* NULL pointer or an argument outside its documented range */
    RS_ERR_NO_MEMORY = -2,     /* the caller's arena is smaller than rs_*_mem_required() */
    RS_ERR_CAPACITY = -3,      /* a fixed pool is full; see the module's documented policy */
    RS_ERR_BAD_CONFIG = -4,    /* rs_config_validate() refused a field */
    RS_ERR_BAD_INPUT = -5,     /* the input as a whole is unusable (e.g. a scan with no valid beam) */
    RS_ERR_TIME = -6,          /* a time stamp went backwards */
    RS_ERR_NOT_FOUND = -7,     /* unknown key, id or name */
    RS_ERR_PARSE = -8,         /* text or binary input that does not follow its format */
    RS_ERR_CRC = -9,           /* checksum mismatch */
    RS_ERR_TRUNCATED = -10,    /* input ends before its declared length */
    RS_ERR_UNSUPPORTED = -11,  /* a valid request this build or device does not support */
    RS_ERR_WRONG_SENSOR = -12, /* a profile made for another sensor */
    RS_ERR_VERSION = -13,      /* an unknown major format version */
    RS_ERR_IO = -14,           /* a transport or storage operation failed */
    RS_ERR_TIMEOUT = -15,      /* nothing arrived in time */
    RS_ERR_STATE = -16,        /* the call is not valid in the object's current state */
    RS_ERR_DIVERGED = -17      /* a solver or filter left its trust region; the previous state is kept */
};

/* Returns a static, never-NULL English description of an rs_status_t (negative or not). */
const char *rs_strerror(rs_status_t status);

/* A 2D rigid pose: position of the frame origin and its heading, in the parent frame. */
typedef struct rs_pose2 {
    double x_m;
    double y_m;
    double yaw_rad;
} rs_pose2_t;

/*
 * One planar range scan, as sensors and log readers produce it. The struct BORROWS its arrays:
 * they must stay valid for the duration of the call that receives the scan, and are never
 * written or kept by rangeslam.
 *
 * Beam i has angle angle_rad[i] when angle_rad is not NULL, otherwise
 * angle_min_rad + i * angle_increment_rad, in the sensor frame (x forward, y left).
 * "No return" is a range that is NaN, infinite, zero or negative, or, when the sensor declares
 * its maximum range (max_range_m > 0), a range at or beyond it: many drivers and loggers write a
 * missing return as maximum_range or maximum_range + 1. No-return beams are never hits; they are
 * counted, and may clear free space (filter.missing_data_ray_length).
 * amplitude may be NULL (the sensor reports no intensity); when present it is in the sensor's own
 * units (raw counts for the drivers, the log's remission values for log readers), and the range
 * filter's amplitude threshold (filter.min_amplitude) is in those same units.
 */
typedef struct rs_scan {
    uint64_t stamp_us;
    uint32_t num_beams;
    float angle_min_rad;
    float angle_increment_rad;
    const float *range_m;
    const float *angle_rad; /* optional per-beam angles, NULL for a regular fan */
    const float *amplitude; /* optional per-beam amplitude in the sensor's units, NULL when absent */
    float max_range_m;      /* declared maximum range; 0 = not declared (every finite range is a hit) */
} rs_scan_t;

#define RS_PI 3.14159265358979323846

#ifndef RS_ASSERT
/* Programmer errors (broken invariants), never bad input. Overridable by the board. */
#include <assert.h>
#define RS_ASSERT(cond) assert(cond)
#endif

/* Bad input: return the error code from the calling function, leaving state untouched. */
#define RS_VERIFY(cond, err) \
    do {                     \
        if (!(cond)) {       \
            return (err);    \
        }                    \
    } while (0)

#ifdef __cplusplus
}
#endif

#endif /* RANGESLAM_RS_TYPES_H */
