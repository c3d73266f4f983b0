/*
 * rangeslam drivers — transports: an ops table plus a context, opened by URL.
 *
 *   serial:///dev/ttyUSB0?baud=230400[&dtr=0]   POSIX serial (termios; termios2 for rates such
 *                                               as 128000); dtr=0 clears DTR (RPLIDAR motor)
 *   usb://VID:PID[?ep_in=0x81&ep_out=0x02&xfer=16384&iface=0]   libusb bulk, one transfer a read
 *   can://can0[?fd=1]                           SocketCAN raw, one frame record (rs_can.h) a read
 *   can://can0?rxid=0x3E0&txid=0x3E8           SocketCAN ISO-TP, one PDU a read: the ids this
 *                                               side receives / sends on, as on the host side
 *                                               (profiles/transports.py); the old isotp_rx /
 *                                               isotp_tx still work; interface=socketcan allowed
 *   replay://file.cap[?pace=1]                  a capture (docs/formats/capture.md); pace=1 plays at
 *                                               the recorded pace, default as fast as possible
 *   candump://file.log[?pace=1]                 a can-utils `candump -l` log, one frame record a read
 *   raw://dump.bin[?baud=230400&chunk=256&pace=1]   a plain byte dump of a serial port (`cat
 *                                               /dev/ttyUSB0 > dump.bin`): a stream, chunk bytes a
 *                                               read, each stamped when its last byte would arrive
 *                                               at baud (10 bits a byte, from 0)
 *   loop://[?size=N&drop_ppm=P&flip_ppm=P&fail_after=N&seed=S&us_per_byte=U]
 *                                               in memory: what is written is read back, with faults
 *
 * Reads return one unit (see rs_unit_t) with its arrival time stamp in microseconds: the
 * monotonic clock for live links, the recorded stamp for replays, a virtual clock for loop:// and
 * raw://.
 * Not thread-safe; one transport is driven by one thread.
 */
#ifndef RSDRV_RS_TRANSPORT_H
#define RSDRV_RS_TRANSPORT_H

#include "rs_drv.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RS_URL_MAX_PARAMS 8u

typedef struct rs_url {
    char scheme[16];
    char path[256];
    uint32_t num_params;
    struct {
        char key[24];
        char value[64];
    } params[RS_URL_MAX_PARAMS];
} rs_url_t;

/* Splits "scheme://path?k=v&k2=v2". FILLS *out. Returns 0, RS_ERR_PARSE (no "://", empty
 * scheme, a field too long, too many parameters). OS-free. O(strlen). */
rs_status_t rs_url_parse(const char *url, rs_url_t *out);
/* The value of key, or NULL when absent. */
const char *rs_url_param(const rs_url_t *url, const char *key);
/* An unsigned parameter (decimal or 0x hex): FILLS *out with def when absent. Returns 0 or
 * RS_ERR_PARSE for a malformed number. */
rs_status_t rs_url_param_u32(const rs_url_t *url, const char *key, uint32_t def, uint32_t *out);

typedef struct rs_transport rs_transport_t;

typedef struct rs_transport_ops {
    const char *scheme;
    /* FILLS t->ctx (owned by the transport until close) and t->unit. */
    rs_status_t (*open)(rs_transport_t *t, const rs_url_t *url);
    /* FILLS buf with one unit (at most cap bytes) and *stamp_us. Returns the byte count, 0 at
     * the end of the stream (replay finished, device gone), RS_ERR_TIMEOUT when nothing came
     * within timeout_ms (< 0: wait for ever), RS_ERR_CAPACITY when a datagram exceeds cap,
     * RS_ERR_IO. */
    rs_status_t (*read)(rs_transport_t *t, uint8_t *buf, size_t cap, int32_t timeout_ms, uint64_t *stamp_us);
    /* Sends len bytes (one unit for frame and datagram links). BORROWS buf. Returns len or a
     * negative error; NULL: the link cannot send (RS_ERR_UNSUPPORTED). */
    rs_status_t (*write)(rs_transport_t *t, const uint8_t *buf, size_t len);
    /* Frees the context. Safe on a transport whose open failed. */
    void (*close)(rs_transport_t *t);
} rs_transport_ops_t;

struct rs_transport {
    const rs_transport_ops_t *ops;
    void *ctx;
    rs_unit_t unit;
};

/* Opens a transport by URL (host only). FILLS *t. Returns 0, RS_ERR_PARSE (bad URL),
 * RS_ERR_NOT_FOUND (unknown scheme or device), RS_ERR_UNSUPPORTED (backend not built),
 * RS_ERR_IO (the OS refused; errno tells why). */
rs_status_t rs_transport_open(rs_transport_t *t, const char *url);
rs_status_t rs_transport_read(rs_transport_t *t, uint8_t *buf, size_t cap, int32_t timeout_ms,
                              uint64_t *stamp_us);
rs_status_t rs_transport_write(rs_transport_t *t, const uint8_t *buf, size_t len);
void rs_transport_close(rs_transport_t *t);
/* The backends, NULL-terminated. */
extern const rs_transport_ops_t *const rs_transports[];

/* ---- loop://, OS-free: usable on a microcontroller with caller memory ---- */
typedef struct rs_loop {
    uint8_t *buf;          /* BORROWED ring storage */
    size_t cap;
    size_t head, count;
    uint32_t drop_ppm;     /* each byte read is dropped with this probability (per million) */
    uint32_t flip_ppm;     /* ... or gets one random bit flipped */
    uint64_t fail_after;   /* reads fail with RS_ERR_IO once this many bytes were delivered; 0 off */
    uint32_t us_per_byte;  /* virtual clock: stamp = bytes delivered x us_per_byte */
    uint64_t delivered;
    uint64_t dropped, flipped;
    uint32_t rng;          /* xorshift32 state, seeded: the faults are reproducible */
} rs_loop_t;

/* FILLS *l; BORROWS buf for the link's lifetime. seed 0 is replaced by 1. */
void rs_loop_init(rs_loop_t *l, uint8_t *buf, size_t cap, uint32_t seed);
/* Appends bytes as if the device sent them. Returns len or RS_ERR_CAPACITY (nothing written). */
rs_status_t rs_loop_inject(rs_loop_t *l, const uint8_t *data, size_t len);
/* Reads up to cap bytes after the faults; returns the count, 0 when empty, RS_ERR_IO once
 * fail_after is reached. FILLS *stamp_us. */
rs_status_t rs_loop_read(rs_loop_t *l, uint8_t *buf, size_t cap, uint64_t *stamp_us);
/* Binds an rs_transport_t to an initialised loop (ctx = l; close does not free it). */
void rs_loop_transport(rs_loop_t *l, rs_transport_t *t);
extern const rs_transport_ops_t rs_loop_ops;

#ifdef __cplusplus
}
#endif

#endif /* RSDRV_RS_TRANSPORT_H */
