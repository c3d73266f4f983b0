/* The device runtime: core + A/B profile store + profile link; see rs_device.h. */
#include <math.h>
#include <string.h>

#include "rsdrv/rs_device.h"
#include "rsdrv/rs_drv.h"

static rs_pose2_t compose(rs_pose2_t a, rs_pose2_t b)
{
    double c = cos(a.yaw_rad);
    double s = sin(a.yaw_rad);
    rs_pose2_t r = {a.x_m + c * b.x_m - s * b.y_m, a.y_m + s * b.x_m + c * b.y_m, a.yaw_rad + b.yaw_rad};
    r.yaw_rad = atan2(sin(r.yaw_rad), cos(r.yaw_rad));
    return r;
}

static rs_pose2_t inverse(rs_pose2_t a)
{
    double c = cos(a.yaw_rad);
    double s = sin(a.yaw_rad);
    rs_pose2_t r = {-(c * a.x_m + s * a.y_m), s * a.x_m - c * a.y_m, -a.yaw_rad};
    return r;
}

static int32_t fits(const rs_device_t *dev, const rs_config_t *cfg)
{
    size_t need = rs_slam_mem_required(cfg);
    return need > 0u && need <= dev->cfg.arena_bytes;
}

/* Link hooks. */
static rs_status_t on_commit(void *ctx, const uint8_t *blob, size_t len, const rs_config_t *cfg, uint16_t *detail)
{
    rs_device_t *dev = (rs_device_t *)ctx;
    (void)detail;
    RS_VERIFY(fits(dev, cfg), RS_ERR_NO_MEMORY);
    if (dev->has_store) {
        rs_status_t st = rs_profile_store_write(&dev->store, blob, len, dev->scratch);
        if (st < 0) {
            return st;
        }
    }
    rs_profile_header_t h;
    (void)rs_profile_check(blob, len, &h);
    memcpy(dev->running, blob, len);
    dev->running_len = (uint32_t)len;
    dev->running_source = RS_LINK_SOURCE_STORED;
    dev->pending_cfg = *cfg;
    dev->pending_seq = h.seq;
    dev->pending = 1;
    return RS_OK;
}

static rs_status_t on_running(void *ctx, const uint8_t **blob, uint32_t *source)
{
    rs_device_t *dev = (rs_device_t *)ctx;
    *blob = dev->running;
    *source = dev->running_source;
    return (rs_status_t)dev->running_len;
}

static rs_status_t on_provision(void *ctx, const uint8_t key[RS_SIG_KEY_BYTES])
{
    rs_device_t *dev = (rs_device_t *)ctx;
    return rs_key_store_provision(&dev->keys, key);
}

static rs_status_t on_status(void *ctx, uint8_t *out, size_t cap)
{
    rs_device_status_t st;
    rs_device_get_status((const rs_device_t *)ctx, &st);
    return rs_device_status_encode(&st, out, cap);
}

/* Loads the stored profile into *cfg; 1 when one applies, 0 when the default must run. */
static rs_status_t load_stored(rs_device_t *dev, rs_config_t *cfg, uint32_t *seq)
{
    rs_status_t n = rs_profile_store_load(&dev->store, dev->running, sizeof dev->running);
    if (n == RS_ERR_NOT_FOUND) {
        return 0;
    }
    if (n < 0) {
        return n;
    }
    *cfg = dev->cfg.board_default;
    rs_profile_info_t info;
    if (rs_profile_apply(dev->running, (size_t)n, dev->cfg.sensor_id, cfg, &info) < 0 || !fits(dev, cfg)) {
        dev->stored_profile_rejected++;
        return 0;
    }
    dev->running_len = (uint32_t)n;
    *seq = info.header.seq;
    return 1;
}

rs_status_t rs_device_init(rs_device_t *dev, const rs_device_config_t *cfg)
{
    RS_VERIFY(dev != NULL && cfg != NULL && cfg->arena != NULL, RS_ERR_INVALID_ARG);
    memset(dev, 0, sizeof *dev);
    dev->cfg = *cfg;
    RS_VERIFY(rs_config_validate(&cfg->board_default, NULL) == RS_OK, RS_ERR_BAD_CONFIG);
    RS_VERIFY(fits(dev, &cfg->board_default), RS_ERR_NO_MEMORY);

    rs_config_t run = cfg->board_default;
    uint32_t seq = 0;
    rs_status_t loaded = 0;
    if (cfg->flash != NULL) {
        rs_status_t st = rs_profile_store_init(&dev->store, cfg->flash, cfg->first_block);
        if (st < 0) {
            return st;
        }
        dev->has_store = 1;
        if (cfg->flash->block_count - cfg->first_block >= 3u) {
            st = rs_key_store_init(&dev->keys, cfg->flash, cfg->first_block + 2u);
            if (st < 0) {
                return st;
            }
            dev->has_key_store = 1;
        }
        loaded = load_stored(dev, &run, &seq);
        if (loaded < 0) {
            return loaded;
        }
    }
    if (loaded == 1) {
        dev->running_source = RS_LINK_SOURCE_STORED;
    } else {
        run = cfg->board_default;
        rs_status_t n = rs_profile_encode(&run, cfg->sensor_id, 0, 0, dev->running, sizeof dev->running);
        if (n < 0) {
            return n;
        }
        dev->running_len = (uint32_t)n;
        dev->running_source = RS_LINK_SOURCE_DEFAULT;
    }
    rs_status_t st = rs_slam_init(&dev->slam, &run, cfg->arena, cfg->arena_bytes);
    if (st < 0) {
        return st;
    }
    dev->active = run;
    dev->active_seq = seq;
    dev->active_source = dev->running_source;
    dev->generation = 1;
    rs_link_device_ops_t ops = {dev, &dev->cfg.board_default, on_commit, on_running, on_status,
                                dev->has_key_store ? on_provision : NULL};
    uint32_t caps = RS_LINK_CAP_LIVE_APPLY | (dev->has_store ? RS_LINK_CAP_AB_STORE : 0u);
    st = rs_link_server_init(&dev->link, &ops, cfg->sensor_id, caps);
    if (st < 0 || !dev->has_key_store) {
        return st;
    }
    uint8_t key[RS_SIG_KEY_BYTES];
    st = rs_key_store_load(&dev->keys, key);
    if (st == RS_ERR_NOT_FOUND) {
        return RS_OK; /* not provisioned (or a provisioning cut short): unsigned profiles run */
    }
    return st < 0 ? st : rs_link_server_set_key(&dev->link, key);
}

/* Re-initialises the core with the pending profile; the map restarts at the current pose. */
static rs_status_t switch_profile(rs_device_t *dev)
{
    dev->pending = 0;
    rs_status_t st = rs_slam_init(&dev->slam, &dev->pending_cfg, dev->cfg.arena, dev->cfg.arena_bytes);
    if (st < 0) {
        /* COMMIT checked the arena, so this is a broken invariant; keep the device running. */
        (void)rs_slam_init(&dev->slam, &dev->active, dev->cfg.arena, dev->cfg.arena_bytes);
        return st;
    }
    dev->active = dev->pending_cfg;
    dev->active_seq = dev->pending_seq;
    dev->active_source = RS_LINK_SOURCE_STORED;
    dev->origin = dev->last_pose;
    dev->odom_origin = dev->last_odom;
    dev->odom_origin_set = dev->have_odom;
    dev->generation++;
    return RS_OK;
}

rs_status_t rs_device_add_scan(rs_device_t *dev, const rs_scan_t *scan, const rs_pose2_t *odom, rs_pose2_t *pose)
{
    RS_VERIFY(dev != NULL && dev->slam != NULL && scan != NULL, RS_ERR_INVALID_ARG);
    rs_status_t sw = RS_OK;
    if (dev->pending) {
        sw = switch_profile(dev);
    }
    dev->scans++;
    rs_pose2_t rel;
    const rs_pose2_t *odom_in = NULL;
    if (odom != NULL) {
        if (!dev->odom_origin_set) {
            dev->odom_origin = *odom;
            dev->odom_origin_set = 1;
        }
        rel = compose(inverse(dev->odom_origin), *odom);
        odom_in = &rel;
    }
    rs_scan_result_t res;
    rs_status_t st = rs_slam_add_scan(dev->slam, scan, odom_in, &res);
    if (odom != NULL) {
        dev->last_odom = *odom;
        dev->have_odom = 1;
    }
    if (st >= 0) {
        dev->last_pose = compose(dev->origin, res.pose);
    }
    if (pose != NULL) {
        *pose = dev->last_pose;
    }
    return sw < 0 ? sw : st;
}

rs_status_t rs_device_handle(rs_device_t *dev, const uint8_t *req, size_t len, uint64_t now_us, uint8_t *rsp,
                             size_t cap)
{
    RS_VERIFY(dev != NULL, RS_ERR_INVALID_ARG);
    return rs_link_server_handle(&dev->link, req, len, now_us, rsp, cap);
}

void rs_device_get_status(const rs_device_t *dev, rs_device_status_t *st)
{
    RS_ASSERT(dev != NULL && st != NULL);
    memset(st, 0, sizeof *st);
    rs_profile_header_t h;
    if (rs_profile_check(dev->running, dev->running_len, &h) > 0) {
        st->running_seq = h.seq;
    }
    st->active_seq = dev->active_seq;
    st->source = dev->active_source;
    st->pending = (uint32_t)dev->pending;
    st->generation = dev->generation;
    st->scans = dev->scans;
    st->pose = dev->last_pose;
    if (dev->slam != NULL) {
        st->nodes = rs_slam_num_nodes(dev->slam);
        rs_slam_get_stats(dev->slam, &st->slam);
    }
}

static void put_f32(uint8_t *p, double v)
{
    float f = (float)v;
    uint32_t u;
    memcpy(&u, &f, sizeof u);
    rs_put_le32(p, u);
}

rs_status_t rs_device_status_encode(const rs_device_status_t *st, uint8_t *out, size_t cap)
{
    RS_VERIFY(st != NULL && out != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(cap >= 60u, RS_ERR_CAPACITY);
    rs_put_le32(out + 0, st->running_seq);
    rs_put_le32(out + 4, st->active_seq);
    out[8] = (uint8_t)st->source;
    out[9] = (uint8_t)st->pending;
    rs_put_le16(out + 10, (uint16_t)st->generation);
    rs_put_le32(out + 12, (uint32_t)st->scans);
    rs_put_le32(out + 16, st->nodes);
    put_f32(out + 20, st->pose.x_m);
    put_f32(out + 24, st->pose.y_m);
    put_f32(out + 28, st->pose.yaw_rad);
    rs_put_le32(out + 32, st->slam.submaps);
    rs_put_le32(out + 36, st->slam.loop_closures);
    rs_put_le32(out + 40, (uint32_t)st->slam.beams_out_of_range);
    rs_put_le32(out + 44, (uint32_t)st->slam.beams_in);
    rs_put_le32(out + 48, (uint32_t)st->slam.scans_rejected);
    rs_put_le32(out + 52, (uint32_t)st->slam.arena_used_bytes);
    rs_put_le32(out + 56, st->slam.capacity_errors);
    return 60;
}
