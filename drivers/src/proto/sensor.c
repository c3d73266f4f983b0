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

const rs_sensor_desc_t *rs_sensor_find(const char *name)
{
    if (!name) {
        return NULL;
    }
    for (uint32_t i = 0; rs_sensors[i]; i++) {
        if (strcmp(rs_sensors[i]->name, name) == 0) {
            return rs_sensors[i];
        }
    }
    return NULL;
}
