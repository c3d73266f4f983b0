/* serial:// — POSIX serial ports (termios). The only file that includes termios.h. */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdlib.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include "host.h"

typedef struct serial_ctx {
    int fd;
    uint32_t baud;
    int dtr_supported; /* 0 on a pty, where modem lines answer ENOTTY */
} serial_ctx_t;

static speed_t std_speed(uint32_t baud)
{
    switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    case 1000000: return B1000000;
    default: return 0;
    }
}

static rs_status_t serial_open(rs_transport_t *t, const rs_url_t *url)
{
    uint32_t baud, dtr;
    RS_VERIFY(url->path[0] == '/', RS_ERR_PARSE);
    RS_VERIFY(rs_url_param_u32(url, "baud", 115200, &baud) == RS_OK && baud > 0, RS_ERR_PARSE);
    RS_VERIFY(rs_url_param_u32(url, "dtr", 1, &dtr) == RS_OK, RS_ERR_PARSE);
    serial_ctx_t *c = calloc(1, sizeof *c);
    RS_VERIFY(c, RS_ERR_NO_MEMORY);
    t->ctx = c;
    t->unit = RS_UNIT_STREAM;
    c->baud = baud;
    c->fd = open(url->path, O_RDWR | O_NOCTTY | O_CLOEXEC);
    if (c->fd < 0) {
        return errno == ENOENT ? RS_ERR_NOT_FOUND : RS_ERR_IO;
    }
    struct termios tio;
    if (tcgetattr(c->fd, &tio) != 0) {
        return RS_ERR_IO;
    }
    cfmakeraw(&tio);
    tio.c_cflag |= CLOCAL | CREAD;
    tio.c_cc[VMIN] = 0;
    tio.c_cc[VTIME] = 0;
    speed_t sp = std_speed(baud);
    if (sp) {
        cfsetispeed(&tio, sp);
        cfsetospeed(&tio, sp);
    }
    if (tcsetattr(c->fd, TCSANOW, &tio) != 0) {
        return RS_ERR_IO;
    }
    if (!sp && rs_serial_set_baud_any(c->fd, baud) != RS_OK) {
        return RS_ERR_IO; /* e.g. 128000 (YDLIDAR X4) on a driver without BOTHER */
    }
    int bits = TIOCM_DTR;
    c->dtr_supported = ioctl(c->fd, dtr ? TIOCMBIS : TIOCMBIC, &bits) == 0;
    (void)tcflush(c->fd, TCIFLUSH);
    return RS_OK;
}

static rs_status_t serial_read(rs_transport_t *t, uint8_t *buf, size_t cap, int32_t timeout_ms,
                               uint64_t *stamp_us)
{
    serial_ctx_t *c = t->ctx;
    short revents = 0;
    rs_status_t ready = rs_host_wait_readable(c->fd, timeout_ms, &revents);
    if (ready != RS_OK) {
        return ready;
    }
    ssize_t n = read(c->fd, buf, cap);
    *stamp_us = rs_host_now_us();
    if (n < 0) {
        /* A pty whose other side closed reports EIO: the stream ended. */
        return errno == EIO ? 0 : (errno == EAGAIN ? RS_ERR_TIMEOUT : RS_ERR_IO);
    }
    if (n == 0 && (revents & POLLHUP)) {
        return 0;
    }
    return n == 0 ? RS_ERR_TIMEOUT : (rs_status_t)n;
}

static rs_status_t serial_write(rs_transport_t *t, const uint8_t *buf, size_t len)
{
    serial_ctx_t *c = t->ctx;
    size_t off = 0;
    while (off < len) {
        ssize_t n = write(c->fd, buf + off, len - off);
        if (n < 0) {
            if (errno == EINTR) {
                continue;
            }
            return RS_ERR_IO;
        }
        off += (size_t)n;
    }
    return (rs_status_t)len;
}

static void serial_close(rs_transport_t *t)
{
    serial_ctx_t *c = t->ctx;
    if (c) {
        if (c->fd >= 0) {
            close(c->fd);
        }
        free(c);
    }
    t->ctx = NULL;
}

const rs_transport_ops_t rs_serial_ops = {
    .scheme = "serial", .open = serial_open, .read = serial_read, .write = serial_write, .close = serial_close,
};
