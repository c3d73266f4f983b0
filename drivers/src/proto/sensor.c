/* The sensor registry. OS-free, static const data only. */
#include "rsdrv/rs_sensor.h"

#include <string.h>

#include "rsdrv/rs_canrange.h"
#include "rsdrv/rs_itof.h"
#include "rsdrv/rs_ld06.h"
#include "rsdrv/rs_rplidar.h"
#include "rsdrv/rs_ydlidar.h"

const rs_sensor_desc_t *const rs_sensors[] = {
    &rs_sensor_ld06, &rs_sensor_rplidar, &rs_sensor_rplidar_express, &rs_sensor_ydlidar_x4,
    &rs_sensor_itof, &rs_sensor_tf03,    &rs_sensor_canscan,         NULL,
};

/* The drivers' spellings before they took the profiles' (rs_sensor.h). */
static const char *const k_aliases[][2] = {
    {"ydlidar-x4", "ydlidar_x4"},
    {"tf03", "tf03_can"},
    {"rplidar-express", "rplidar_express"},
};

const rs_sensor_desc_t *rs_sensor_find(const char *name)
{
    if (!name) {
        return NULL;
    }
    for (uint32_t i = 0; i < sizeof k_aliases / sizeof k_aliases[0]; i++) {
        if (strcmp(name, k_aliases[i][0]) == 0) {
            name = k_aliases[i][1];
        }
    }
    for (uint32_t i = 0; rs_sensors[i]; i++) {
        if (strcmp(rs_sensors[i]->name, name) == 0) {
            return rs_sensors[i];
        }
    }
    return NULL;
}

rs_status_t rs_sensor_feed_unit(const rs_sensor_desc_t *d, void *state, rs_unit_t unit, const uint8_t *data,
                                size_t len, uint64_t stamp_us, rs_scan_fn on_scan, void *ctx)
{
    RS_VERIFY(d != NULL && state != NULL && (data != NULL || len == 0), RS_ERR_INVALID_ARG);
    while (len > 0) {
        size_t used = 0;
        rs_status_t st = d->feed(state, unit, data, len, stamp_us, &used);
        if (st < 0) {
            return st;
        }
        if (st == 1 && on_scan != NULL) {
            rs_scan_t scan;
            d->get_scan(state, &scan);
            on_scan(ctx, &scan);
        }
        data += used;
        len -= used;
        if (used == 0 && st != 1) {
            break; /* a parser that takes nothing more from this unit */
        }
    }
    return RS_OK;
}
