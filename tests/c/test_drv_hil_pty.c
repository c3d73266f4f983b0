#define _XOPEN_SOURCE 600 /* posix_openpt and friends */
/* HIL replay over a pseudo-terminal, no hardware: a simulated robot's scans are emulated as an
 * LD06 byte stream and written into a pty by a child process; the real termios driver, the LD06
 * parser and the SLAM core map it. The same stream fed from a capture file (replay://) must give
 * bit-identical scans, poses and map. */
#include <fcntl.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

#include "rangeslam/rs_slam.h"
#include "rsdrv/rs_capture.h"
#include "rsdrv/rs_ld06.h"
#include "rsdrv/rs_transport.h"

#define NUM_SCANS 40
#define BEAMS 360
#define MAX_OUT (NUM_SCANS + 2)

/* A 8 m x 5 m room with a 0.6 m pillar: the simulated world. */
static float raycast(double x, double y, double a)
{
    double dx = cos(a), dy = sin(a), best = 1e9;
    const double walls[4][4] = {{-2, -2, 6, -2}, {6, -2, 6, 3}, {6, 3, -2, 3}, {-2, 3, -2, -2}};
    const double pillar[4][4] = {{2, 0.6, 2.6, 0.6}, {2.6, 0.6, 2.6, 1.2}, {2.6, 1.2, 2, 1.2}, {2, 1.2, 2, 0.6}};
    for (int k = 0; k < 8; k++) {
        const double *s = k < 4 ? walls[k] : pillar[k - 4];
        double ex = s[2] - s[0], ey = s[3] - s[1];
        double den = dx * ey - dy * ex;
        if (fabs(den) < 1e-12) {
            continue;
        }
        double t = ((s[0] - x) * ey - (s[1] - y) * ex) / den;
        double u = ((s[0] - x) * dy - (s[1] - y) * dx) / den;
        if (t > 0 && u >= 0 && u <= 1 && t < best) {
            best = t;
        }
    }
    return best < 12.0 ? (float)best : 0.0f;
}

static rs_pose2_t true_pose(int k)
{
    rs_pose2_t p = {0.05 * k, 0.02 * k, 0.01 * k};
    return p;
}

typedef struct bytes {
    uint8_t *data;
    size_t len, cap;
} bytes_t;

static rs_status_t collect(void *ctx, rs_unit_t unit, const uint8_t *d, size_t n)
{
    (void)unit;
    bytes_t *b = ctx;
    if (b->len + n > b->cap) {
        b->cap = (b->len + n) * 2;
        b->data = realloc(b->data, b->cap);
    }
    memcpy(b->data + b->len, d, n);
    b->len += n;
    return RS_OK;
}

/* The emulated device's byte stream for the whole run. */
static bytes_t make_stream(void)
{
    bytes_t b = {NULL, 0, 0};
    uint8_t enc[256];
    rs_sensor_ld06.enc_init(enc, 10.0f);
    static float ranges[BEAMS];
    for (int k = 0; k < NUM_SCANS; k++) {
        rs_pose2_t p = true_pose(k);
        for (int i = 0; i < BEAMS; i++) {
            ranges[i] = raycast(p.x_m, p.y_m, p.yaw_rad + i * RS_PI / 180.0);
        }
        rs_scan_t s = {0, BEAMS, 0.0f, (float)(RS_PI / 180.0), ranges, NULL, NULL, 0.0f};
        assert_int_equal(rs_sensor_ld06.encode(enc, &s, collect, &b), RS_OK);
    }
    return b;
}

typedef struct decoded {
    uint32_t n;
    uint32_t beams[MAX_OUT];
    float range[MAX_OUT][512];
    float angle[MAX_OUT][512];
    rs_parser_stats_t stats;
} decoded_t;

/* Reads a transport to its end through the LD06 parser. */
static void decode_link(rs_transport_t *t, decoded_t *out)
{
    rs_ld06_t *p = malloc(sizeof *p);
    rs_ld06_init(p, NULL);
    memset(out, 0, sizeof *out);
    uint8_t buf[4096];
    for (;;) {
        uint64_t stamp;
        rs_status_t n = rs_transport_read(t, buf, sizeof buf, 3000, &stamp);
        assert_true(n >= 0); /* a timeout here means the writer stalled */
        if (n == 0) {
            break;
        }
        size_t off = 0;
        while (off < (size_t)n) {
            size_t used;
            rs_status_t k = rs_ld06_feed(p, buf + off, (size_t)n - off, stamp, &used);
            off += used;
            if (k == 1 && out->n < MAX_OUT) {
                rs_scan_t s;
                rs_ld06_get_scan(p, &s);
                assert_true(s.num_beams <= 512);
                out->beams[out->n] = s.num_beams;
                memcpy(out->range[out->n], s.range_m, s.num_beams * sizeof(float));
                memcpy(out->angle[out->n], s.angle_rad, s.num_beams * sizeof(float));
                out->n++;
            }
        }
    }
    out->stats = p->stats;
    free(p);
}

typedef struct mapped {
    uint32_t nodes;
    rs_pose2_t last;
    rs_map_raster_t raster;
    uint32_t occupied;
} mapped_t;

/* Maps decoded scans; stamps come from the sensor's own clock (scan k at k x 100 ms), since
 * arrival times differ between a pty and a file by nature. */
static void map_scans(const decoded_t *d, mapped_t *m)
{
    rs_config_t cfg;
    rs_config_default(&cfg);
    size_t need = rs_slam_mem_required(&cfg);
    assert_true(need > 0);
    void *arena = malloc(need);
    rs_slam_t *slam = NULL;
    assert_int_equal(rs_slam_init(&slam, &cfg, arena, need), RS_OK);
    for (uint32_t k = 0; k < d->n; k++) {
        rs_scan_t s = {(uint64_t)k * 100000u, d->beams[k], d->angle[k][0], 0.0f, d->range[k], d->angle[k], NULL, 0.0f};
        rs_pose2_t odom = true_pose((int)k);
        assert_true(rs_slam_add_scan(slam, &s, &odom, NULL) >= 0);
    }
    assert_true(rs_slam_finish(slam) >= 0);
    m->nodes = rs_slam_num_nodes(slam);
    m->last = rs_slam_current_pose(slam);
    memset(&m->raster, 0, sizeof m->raster);
    assert_int_equal(rs_slam_map_bounds(slam, 0.05f, 4, &m->raster), RS_OK);
    size_t cells = (size_t)m->raster.width * m->raster.height;
    m->raster.cells = malloc(cells);
    m->raster.scratch = malloc(cells * sizeof(int16_t));
    assert_int_equal(rs_slam_render_map(slam, &m->raster), RS_OK);
    m->occupied = 0;
    for (size_t i = 0; i < cells; i++) {
        m->occupied += m->raster.cells[i] == 0;
    }
    free(m->raster.scratch);
    free(arena);
}

static void test_pty_stream_maps_bit_identical_to_the_file(void **state)
{
    (void)state;
    bytes_t stream = make_stream();

    /* the file path: one capture record per 47-byte packet, through replay:// */
    char path[] = "/tmp/rs_hil_pty_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    FILE *f = fdopen(fd, "wb");
    uint8_t hdr[RS_CAPTURE_FILE_HEADER], rec[128];
    rs_capture_file_header(hdr);
    fwrite(hdr, 1, sizeof hdr, f);
    for (size_t off = 0; off < stream.len; off += RS_LD06_PACKET_BYTES) {
        rs_status_t n = rs_capture_encode_record(off * 43u, RS_UNIT_STREAM, RS_CAPTURE_RX, stream.data + off,
                                                 RS_LD06_PACKET_BYTES, rec, sizeof rec);
        assert_true(n > 0);
        fwrite(rec, 1, (size_t)n, f);
    }
    fclose(f);
    char url[128];
    snprintf(url, sizeof url, "replay://%s", path);
    rs_transport_t file_link;
    assert_int_equal(rs_transport_open(&file_link, url), RS_OK);
    decoded_t *from_file = malloc(sizeof *from_file);
    decode_link(&file_link, from_file);
    rs_transport_close(&file_link);
    unlink(path);

    /* the pty path: the real termios driver on the slave, the emulated device on the master */
    int master = posix_openpt(O_RDWR | O_NOCTTY);
    assert_true(master >= 0);
    assert_int_equal(grantpt(master), 0);
    assert_int_equal(unlockpt(master), 0);
    snprintf(url, sizeof url, "serial://%s?baud=230400", ptsname(master));
    rs_transport_t tty;
    assert_int_equal(rs_transport_open(&tty, url), RS_OK);
    pid_t child = fork();
    assert_true(child >= 0);
    if (child == 0) {
        for (size_t off = 0; off < stream.len;) {
            size_t n = stream.len - off < 940 ? stream.len - off : 940; /* 20 packets, odd boundaries */
            ssize_t w = write(master, stream.data + off, n);
            if (w <= 0) {
                _exit(1);
            }
            off += (size_t)w;
            usleep(2000);
        }
        usleep(300000); /* let the reader drain before the hang-up */
        close(master);
        _exit(0);
    }
    close(master);
    decoded_t *from_pty = malloc(sizeof *from_pty);
    decode_link(&tty, from_pty);
    rs_transport_close(&tty);
    int status = 0;
    waitpid(child, &status, 0);
    assert_true(WIFEXITED(status) && WEXITSTATUS(status) == 0);

    /* scans: bit for bit */
    assert_int_equal(from_file->n, NUM_SCANS - 1); /* the last turn never closes */
    assert_int_equal(from_pty->n, from_file->n);
    assert_int_equal(from_pty->stats.packets_ok, stream.len / RS_LD06_PACKET_BYTES);
    assert_int_equal(from_pty->stats.crc_errors, 0);
    for (uint32_t k = 0; k < from_file->n; k++) {
        assert_int_equal(from_pty->beams[k], 456); /* 4500 points/s at 10 Hz, whole packets */
        assert_int_equal(from_pty->beams[k], from_file->beams[k]);
        assert_memory_equal(from_pty->range[k], from_file->range[k], from_file->beams[k] * sizeof(float));
        assert_memory_equal(from_pty->angle[k], from_file->angle[k], from_file->beams[k] * sizeof(float));
    }

    /* maps: bit for bit, and not trivially empty */
    mapped_t a, b;
    map_scans(from_file, &a);
    map_scans(from_pty, &b);
    assert_true(a.nodes >= 3);
    assert_true(a.occupied > 100);
    assert_int_equal(a.nodes, b.nodes);
    assert_memory_equal(&a.last, &b.last, sizeof a.last);
    assert_int_equal(a.raster.width, b.raster.width);
    assert_int_equal(a.raster.height, b.raster.height);
    assert_memory_equal(a.raster.cells, b.raster.cells, (size_t)a.raster.width * a.raster.height);
    /* the map is where the robot went: the final pose within 0.2 m of the truth */
    rs_pose2_t truth = true_pose((int)from_file->n - 1);
    assert_true(fabs(a.last.x_m - truth.x_m) < 0.2 && fabs(a.last.y_m - truth.y_m) < 0.2);
    free(a.raster.cells);
    free(b.raster.cells);
    free(from_file);
    free(from_pty);
    free(stream.data);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_pty_stream_maps_bit_identical_to_the_file),
    };
    return cmocka_run_group_tests_name("drivers HIL pty", tests, NULL, NULL);
}
