/*
 * The device runtime: the SLAM core, its profile (A/B store) and the profile link, as one
 * OS-free object that rangeslamd (Linux boards) and the MCU firmware both drive.
 *
 * Profiles: a profile is a delta against the board's default config (rs_config_default() plus
 * the board file's [profile]: capacities belong to the board, tuned parameters to the profile).
 * At init the newest valid stored profile is applied onto the board default; when
 * there is none (fresh flash), or it no longer validates or fits the arena, the board's default
 * config runs (INFO reports source DEFAULT). A profile committed over the link is stored at
 * once and becomes the running profile (INFO reports its sequence); the core switches to it at
 * the next scan boundary (the start of rs_device_add_scan).
 *
 * Switching re-initialises the core in the same arena, for every profile: the core has no
 * in-place parameter update, and a re-init is the one path that is correct for capacity
 * changes too. The new map starts at the robot's pose at the switch; poses reported by the
 * device stay continuous (device frame = origin at switch composed with the new map frame),
 * and odometry is fed to the new core relative to the odometry at the switch.
 *
 * Signed profiles: when the flash has a third block (first_block + 2), it holds the profile-signing
 * public key (rs_key_store.h), set once over the link (KEY). With a key stored, COMMIT accepts only
 * profiles signed under it (rs_profile_link.h); without one, or on a flash of two blocks, the device
 * accepts profiles exactly as an unkeyed device always has. Stored profiles are not re-verified at
 * boot: they were verified before they were written, and the flash is trusted as the firmware is.
 */
#ifndef RSDRV_RS_DEVICE_H
#define RSDRV_RS_DEVICE_H

#include "rangeslam/rs_config.h"
#include "rangeslam/rs_key_store.h"
#include "rangeslam/rs_profile.h"
#include "rangeslam/rs_profile_store.h"
#include "rangeslam/rs_slam.h"
#include "rsdrv/rs_profile_link.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct rs_device_config {
    uint32_t sensor_id;
    void *arena; /* LENT by the caller for the device's lifetime; every core init uses it */
    size_t arena_bytes;
    const rs_blockdev_t *flash; /* LENT; NULL: profiles live in RAM only (lost at reset) */
    uint32_t first_block;       /* A/B slots: first_block and first_block + 1; the key: + 2 */
    rs_config_t board_default;  /* runs when no stored profile applies */
} rs_device_config_t;

/* Compact status for STATUS_R and logs. Layout on the wire: docs/protocols/profile-link.md. */
typedef struct rs_device_status {
    uint32_t running_seq;   /* the stored / committed profile */
    uint32_t active_seq;    /* the profile the core runs now */
    uint32_t source;        /* rs_link_source of the active profile */
    uint32_t pending;       /* 1 while a committed profile waits for the next scan */
    uint32_t generation;    /* core initialisations so far (1 + profile switches) */
    uint64_t scans;         /* scans given to the device */
    uint32_t nodes;         /* of the current core instance */
    rs_pose2_t pose;        /* device frame */
    rs_slam_stats_t slam;   /* of the current core instance */
} rs_device_status_t;

typedef struct rs_device {
    rs_device_config_t cfg;
    rs_profile_store_t store;
    int32_t has_store;
    rs_key_store_t keys;
    int32_t has_key_store; /* the flash has the key block */
    rs_slam_t *slam;
    rs_config_t active;
    uint32_t active_seq;
    uint32_t active_source;
    uint8_t running[RS_PROFILE_MAX_BYTES]; /* the blob INFO and GET report */
    uint32_t running_len;
    uint32_t running_source;
    rs_config_t pending_cfg;
    uint32_t pending_seq;
    int32_t pending;
    uint8_t scratch[RS_PROFILE_MAX_BYTES];
    rs_pose2_t origin;       /* new map frame in the device frame */
    rs_pose2_t odom_origin;  /* odometry at the switch */
    int32_t odom_origin_set;
    rs_pose2_t last_pose;    /* device frame */
    rs_pose2_t last_odom;
    int32_t have_odom;
    uint32_t generation;
    uint64_t scans;
    uint32_t stored_profile_rejected; /* stored profiles that failed to apply at init */
    rs_link_server_t link;
} rs_device_t;

/* Builds the device: loads the store and the key, initialises the core, the link server.
 * BORROWS cfg (copied). Returns RS_OK, RS_ERR_BAD_CONFIG (board default invalid),
 * RS_ERR_NO_MEMORY (the board default does not fit the arena), RS_ERR_IO (flash read failed),
 * RS_ERR_INVALID_ARG. A stored profile that fails is skipped and counted, never fatal. */
rs_status_t rs_device_init(rs_device_t *dev, const rs_device_config_t *cfg);

/* Feeds one scan, switching profile first when one is pending. Returns what rs_slam_add_scan
 * returns; on a failed switch (cannot happen for a profile accepted by COMMIT, which checked the
 * arena) the previous config is re-initialised and RS_ERR_NO_MEMORY/BAD_CONFIG returned.
 * FILLS *pose (device frame) when not NULL. */
rs_status_t rs_device_add_scan(rs_device_t *dev, const rs_scan_t *scan, const rs_pose2_t *odom, rs_pose2_t *pose);

/* Handles one profile-link request (see rs_link_server_handle). */
rs_status_t rs_device_handle(rs_device_t *dev, const uint8_t *req, size_t len, uint64_t now_us, uint8_t *rsp,
                             size_t cap);

/* FILLS *st. O(1). */
void rs_device_get_status(const rs_device_t *dev, rs_device_status_t *st);

/* Serialises a status into the STATUS_R body (little-endian, 60 bytes). Returns its length. */
rs_status_t rs_device_status_encode(const rs_device_status_t *st, uint8_t *out, size_t cap);

#ifdef __cplusplus
}
#endif

#endif /* RSDRV_RS_DEVICE_H */
