/* Helpers shared by the host transport backends (not installed, not for the MCU build). */
#ifndef RSDRV_TRANSPORT_HOST_H
#define RSDRV_TRANSPORT_HOST_H

#include <errno.h>
#include <poll.h>
#include <time.h>

#include "rsdrv/rs_transport.h"

static inline uint64_t rs_host_now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

/* Waits until fd is readable, retrying on EINTR. Returns RS_OK, RS_ERR_TIMEOUT or RS_ERR_IO;
 * FILLS *revents (when not NULL) with what poll reported. */
static inline rs_status_t rs_host_wait_readable(int fd, int32_t timeout_ms, short *revents)
{
    struct pollfd pfd = {.fd = fd, .events = POLLIN};
    int r;
    do {
        r = poll(&pfd, 1, timeout_ms);
    } while (r < 0 && errno == EINTR);
    if (revents != NULL) {
        *revents = pfd.revents;
    }
    return r < 0 ? RS_ERR_IO : (r == 0 ? RS_ERR_TIMEOUT : RS_OK);
}

/* Backend tables, each defined in the one file that includes its OS header. */
extern const rs_transport_ops_t rs_serial_ops;
extern const rs_transport_ops_t rs_usb_ops;
extern const rs_transport_ops_t rs_can_ops;
extern const rs_transport_ops_t rs_replay_ops;
extern const rs_transport_ops_t rs_candump_ops;
extern const rs_transport_ops_t rs_raw_ops;

/* Sets any baud rate with termios2/BOTHER (serial_baud.c; asm/termbits.h clashes with
 * termios.h, hence its own file). Returns 0 or RS_ERR_IO with errno set. */
rs_status_t rs_serial_set_baud_any(int fd, uint32_t baud);

#endif
