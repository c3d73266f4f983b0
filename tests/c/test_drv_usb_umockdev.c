/* HIL replay over USB, no hardware: a umockdev testbed plays the iToF camera (vendor class,
 * bulk IN 0x81 / OUT 0x02) and the real libusb backend (usb://) talks to it. The frames that
 * arrive must decode bit-identically to the same bytes fed straight to the parser.
 * Runs itself under umockdev-wrapper (LD_PRELOAD) and skips, saying why, without umockdev. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "rsdrv/rs_itof.h"
#include "rsdrv/rs_transport.h"

#ifdef RS_HAVE_UMOCKDEV
#include <umockdev.h>

#define W 64u
#define H 16u
#define XFER 512u
#define FRAMES 3u

/* Descriptors: device 1209:0001, one config, one vendor interface, EP 0x81 bulk IN 512 and
 * EP 0x02 bulk OUT 512 (bLength chain: 18 + 9 + 9 + 7 + 7 = 50 bytes). */
static const char descriptors_hex[] =
    "12010002000000400912010000010000000109022000010100803209040000" "02FF0000000705810200020007050202000200";

static void hex(FILE *f, const uint8_t *d, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        fprintf(f, "%02X", d[i]);
    }
}

/* Three frames of the camera: a wall at 1.5 m, a post at 0.9 m in columns 20..27. */
static size_t make_frames(uint8_t *out)
{
    size_t n = 0;
    for (uint32_t k = 0; k < FRAMES; k++) {
        rs_itof_frame_header_t h = {W, H, RS_ITOF_FORMAT_DEPTH_AMP, k, 1000000u + k * 66666u, 50.0f, 31.5f, 7.5f};
        rs_itof_encode_header(&h, out + n);
        n += RS_ITOF_HEADER_BYTES;
        size_t p0 = n;
        for (uint32_t v = 0; v < H; v++) {
            for (uint32_t u = 0; u < W; u++) {
                uint16_t d = (u >= 20 && u < 28) ? 900 : (uint16_t)(1500 + 10 * k);
                out[n] = (uint8_t)d;
                out[n + 1] = (uint8_t)(d >> 8);
                out[n + 2] = 0x20;
                out[n + 3] = 0x03;
                n += 4;
            }
        }
        uint32_t sums[2] = {0, 0};
        rs_itof_checksum_update(sums, out + p0, n - p0);
        for (int b = 0; b < 8; b++) {
            out[n++] = (uint8_t)(sums[b / 4] >> (8 * (b % 4)));
        }
    }
    return n;
}

static uint32_t decode_bytes(const uint8_t *d, size_t n, float *ranges)
{
    rs_itof_t *p = malloc(sizeof *p);
    rs_itof_init(p, NULL);
    uint32_t scans = 0;
    size_t off = 0;
    while (off < n) {
        size_t used;
        rs_status_t k = rs_itof_feed(p, d + off, n - off, 0, &used);
        off += used;
        if (k == 1) {
            rs_scan_t s;
            rs_itof_get_scan(p, &s);
            memcpy(ranges + scans * W, s.range_m, W * sizeof(float));
            scans++;
        }
    }
    free(p);
    return scans;
}

static void test_libusb_backend_reads_the_emulated_itof_camera(void **state)
{
    (void)state;
    static uint8_t stream[FRAMES * (RS_ITOF_HEADER_BYTES + W * H * 4 + RS_ITOF_TRAILER_BYTES)];
    size_t len = make_frames(stream);

    char ioctl_path[] = "/tmp/rs_umockdev_XXXXXX";
    int fd = mkstemp(ioctl_path);
    assert_true(fd >= 0);
    FILE *f = fdopen(fd, "w");
    fprintf(f, "@DEV /dev/bus/usb/001/002\nUSBDEVFS_GET_CAPABILITIES 0 0F000000\n");
    /* the host's start command, then the stream in 512-byte transfers (short at the end) */
    fprintf(f, "USBDEVFS_REAPURBNDELAY 0 3 2 0 0 4 4 0 5253474F\n");
    uint32_t transfers = 0;
    for (size_t off = 0; off < len; off += XFER) {
        size_t n = len - off < XFER ? len - off : XFER;
        fprintf(f, " USBDEVFS_REAPURBNDELAY 0 3 129 0 0 %u %zu 0 ", XFER, n);
        hex(f, stream + off, n);
        fprintf(f, "\n");
        transfers++;
    }
    fclose(f);

    UMockdevTestbed *tb = umockdev_testbed_new();
    assert_true(umockdev_in_mock_environment());
    GError *err = NULL;
    char desc[2048];
    snprintf(desc, sizeof desc,
             "P: /devices/pci0000:00/0000:00:14.0/usb1/1-1\nN: bus/usb/001/002=%s\n"
             "E: BUSNUM=001\nE: DEVNAME=/dev/bus/usb/001/002\nE: DEVNUM=002\nE: DEVTYPE=usb_device\n"
             "E: DRIVER=usb\nE: ID_BUS=usb\nE: ID_MODEL_ID=0001\nE: ID_VENDOR_ID=1209\nE: MAJOR=189\n"
             "E: MINOR=1\nE: PRODUCT=1209/1/100\nE: SUBSYSTEM=usb\nE: TYPE=0/0/0\nA: authorized=1\n"
             "A: bConfigurationValue=1\nA: bDeviceClass=00\nA: bMaxPacketSize0=64\nA: bNumConfigurations=1\n"
             "A: bNumInterfaces= 1\nA: bcdDevice=0100\nA: bmAttributes=80\nA: busnum=1\nH: descriptors=%s\n"
             "A: dev=189:1\nA: devnum=2\nA: devpath=1\nA: idProduct=0001\nA: idVendor=1209\nA: speed=480\n"
             "A: version= 2.00\n",
             descriptors_hex, descriptors_hex);
    assert_true(umockdev_testbed_add_from_string(tb, desc, &err));
    assert_true(umockdev_testbed_load_ioctl(tb, "/dev/bus/usb/001/002", ioctl_path, &err));

    rs_transport_t t;
    rs_status_t opened = rs_transport_open(&t, "usb://1209:0001?xfer=512");
    if (opened != RS_OK) {
        fail_msg("usb://1209:0001: %s", rs_strerror(opened));
    }
    assert_int_equal(t.unit, RS_UNIT_DATAGRAM);
    assert_int_equal(rs_transport_write(&t, (const uint8_t *)"RSGO", 4), 4);
    uint8_t *got = malloc(len);
    size_t have = 0;
    for (uint32_t i = 0; i < transfers; i++) { /* the replay wraps after the last: read exactly */
        uint8_t buf[XFER];
        uint64_t stamp;
        rs_status_t n = rs_transport_read(&t, buf, sizeof buf, 500, &stamp);
        assert_true(n > 0);
        assert_true(have + (size_t)n <= len);
        memcpy(got + have, buf, (size_t)n);
        have += (size_t)n;
    }
    rs_transport_close(&t);
    assert_int_equal(have, len);

    static float via_usb[FRAMES * W], direct[FRAMES * W];
    assert_int_equal(decode_bytes(got, have, via_usb), FRAMES);
    assert_int_equal(decode_bytes(stream, len, direct), FRAMES);
    assert_memory_equal(via_usb, direct, sizeof direct);
    /* beam k is column 63 - k: the post (columns 20..27) is beams 36..43 */
    float x = (24.0f - 31.5f) / 50.0f;
    assert_float_equal(via_usb[63 - 24], 0.9f * sqrtf(1.0f + x * x), 1e-5);
    x = (0.0f - 31.5f) / 50.0f;
    assert_float_equal(via_usb[2 * W + 63], 1.52f * sqrtf(1.0f + x * x), 1e-5);
    free(got);
    g_object_unref(tb);
    unlink(ioctl_path);
}
#endif

int main(int argc, char **argv)
{
    (void)argc;
#ifndef RS_HAVE_UMOCKDEV
    (void)argv;
    printf("[  SKIPPED ] drivers HIL usb: built without libumockdev-dev (make deps installs it)\n");
    return 0;
#else
    if (!getenv("RS_UNDER_UMOCKDEV")) {
        setenv("RS_UNDER_UMOCKDEV", "1", 1);
#if defined(__SANITIZE_ADDRESS__)
        /* the preload library comes before the ASan runtime; tell ASan that is intended */
        char opts[512];
        const char *old = getenv("ASAN_OPTIONS");
        snprintf(opts, sizeof opts, "%s%sverify_asan_link_order=0", old ? old : "", old ? ":" : "");
        setenv("ASAN_OPTIONS", opts, 1);
#endif
        execlp("umockdev-wrapper", "umockdev-wrapper", argv[0], (char *)NULL);
        printf("[  SKIPPED ] drivers HIL usb: umockdev-wrapper not found (apt-get install umockdev)\n");
        return 0;
    }
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_libusb_backend_reads_the_emulated_itof_camera),
    };
    return cmocka_run_group_tests_name("drivers HIL usb (umockdev)", tests, NULL, NULL);
#endif
}
