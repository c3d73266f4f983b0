/* Control ports for the device runtime on Linux: pty, stdio, or a drivers/ transport. */
#define _XOPEN_SOURCE 600 /* posix_openpt, grantpt, unlockpt, ptsname */
#include <errno.h>
#include <fcntl.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "rsrt/ctl_port.h"
#include "rsdrv/rs_can.h"

uint64_t rs_ctl_now_us(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

static rs_status_t write_all(rs_ctl_port_t *p, const uint8_t *buf, size_t len)
{
    if (p->has_transport) {
        rs_status_t n = rs_transport_write(&p->transport, buf, len);
        return n < 0 ? n : RS_OK;
    }
    while (len > 0) {
        ssize_t n = write(p->out_fd, buf, len);
        if (n < 0 && errno == EINTR) {
            continue;
        }
        if (n <= 0) {
            return RS_ERR_IO;
        }
        buf += n;
        len -= (size_t)n;
    }
    return RS_OK;
}

static rs_status_t emit_can(void *ctx, uint32_t id, const uint8_t *data, uint8_t len)
{
    rs_ctl_port_t *p = (rs_ctl_port_t *)ctx;
    if (p->framing == RS_CTL_CANFRAME) {
        rs_can_frame_t f;
        memset(&f, 0, sizeof f);
        f.id = id;
        f.flags = id > 0x7FFu ? RS_CAN_EXT : 0;
        f.len = len;
        memcpy(f.data, data, len);
        uint8_t rec[RS_CAN_RECORD_MAX];
        rs_status_t n = rs_can_record_encode(&f, rec, sizeof rec);
        return n < 0 ? n : write_all(p, rec, (size_t)n);
    }
    char line[64];
    int n = snprintf(line, sizeof line, "%03X#", (unsigned)id);
    for (uint8_t i = 0; i < len; ++i) {
        n += snprintf(line + n, sizeof line - (size_t)n, "%02X", data[i]);
    }
    line[n++] = '\n';
    return write_all(p, (const uint8_t *)line, (size_t)n);
}

rs_status_t rs_ctl_open(rs_ctl_port_t *p, const char *url)
{
    memset(p, 0, sizeof *p);
    p->in_fd = p->out_fd = p->keep_fd = -1;
    rs_url_t u;
    RS_VERIFY(rs_url_parse(url, &u) == RS_OK, RS_ERR_PARSE);
    const char *framing = rs_url_param(&u, "framing");
    p->framing = framing != NULL && strcmp(framing, "can") == 0 ? RS_CTL_CANLINE : RS_CTL_COBS;
    RS_VERIFY(rs_url_param_u32(&u, "txid", 0x7E8u, &p->can_tx_id) == RS_OK, RS_ERR_PARSE);
    RS_VERIFY(rs_url_param_u32(&u, "rxid", 0x7E0u, &p->can_rx_id) == RS_OK, RS_ERR_PARSE);
    if (strcmp(u.scheme, "pty") == 0) {
        int m = posix_openpt(O_RDWR | O_NOCTTY);
        RS_VERIFY(m >= 0, RS_ERR_IO);
        if (grantpt(m) != 0 || unlockpt(m) != 0 || ptsname(m) == NULL) {
            close(m);
            return RS_ERR_IO;
        }
        snprintf(p->pty_path, sizeof p->pty_path, "%s", ptsname(m));
        p->keep_fd = open(p->pty_path, O_RDWR | O_NOCTTY);
        p->in_fd = p->out_fd = m;
    } else if (strcmp(u.scheme, "stdio") == 0) {
        p->in_fd = 0;
        p->out_fd = 1;
    } else {
        rs_status_t st = rs_transport_open(&p->transport, url);
        if (st < 0) {
            return st;
        }
        p->has_transport = 1;
        if (p->transport.unit == RS_UNIT_CAN_FRAME) {
            p->framing = RS_CTL_CANFRAME;
        } else if (p->transport.unit == RS_UNIT_DATAGRAM) {
            p->framing = RS_CTL_DATAGRAM;
        }
    }
    rs_link_deframer_init(&p->deframer);
    rs_isotp_config_t ic = {p->can_tx_id, p->can_rx_id, 0, 0, 0, emit_can, p};
    return rs_isotp_init(&p->isotp, &ic);
}

static rs_status_t respond(rs_ctl_port_t *p, const uint8_t *req, size_t len, rs_ctl_handler_fn h, void *ctx)
{
    uint8_t rsp[RS_LINK_MAX_MESSAGE];
    uint64_t now = rs_ctl_now_us();
    rs_status_t n = h(ctx, req, len, now, rsp, sizeof rsp);
    p->messages++;
    if (n <= 0) {
        return RS_OK;
    }
    if (p->framing == RS_CTL_COBS) {
        uint8_t frame[RS_LINK_MAX_FRAME];
        rs_status_t f = rs_link_frame_encode(rsp, (size_t)n, frame, sizeof frame);
        return f < 0 ? f : write_all(p, frame, (size_t)f);
    }
    if (p->framing == RS_CTL_DATAGRAM) {
        return write_all(p, rsp, (size_t)n);
    }
    /* A request while an answer is still going out is a resend: the host lost that answer's flow
     * control or a frame, and waits for this one. */
    rs_isotp_abort_tx(&p->isotp);
    rs_status_t st = rs_isotp_send(&p->isotp, rsp, (size_t)n, now);
    if (st == RS_OK) {
        (void)rs_isotp_poll(&p->isotp, now);
    }
    return st;
}

static int hexval(char c)
{
    if (c >= '0' && c <= '9') return c - '0';
    if (c >= 'a' && c <= 'f') return c - 'a' + 10;
    if (c >= 'A' && c <= 'F') return c - 'A' + 10;
    return -1;
}

/* One "ID#HEX" line into ISO-TP; returns a completed request's length or 0. */
static rs_status_t canline(rs_ctl_port_t *p, uint8_t *pdu)
{
    p->line[p->line_len] = '\0';
    char *hash = strchr(p->line, '#');
    if (hash == NULL) {
        return 0;
    }
    uint32_t id = (uint32_t)strtoul(p->line, NULL, 16);
    uint8_t data[8];
    uint8_t n = 0;
    for (const char *c = hash + 1; c[0] != '\0' && c[1] != '\0' && n < 8; c += 2) {
        int hi = hexval(c[0]);
        int lo = hexval(c[1]);
        if (hi < 0 || lo < 0) {
            break;
        }
        data[n++] = (uint8_t)(hi << 4 | lo);
    }
    return rs_isotp_on_frame(&p->isotp, id, data, n, rs_ctl_now_us(), pdu, RS_ISOTP_MAX_PDU);
}

rs_status_t rs_ctl_poll(rs_ctl_port_t *p, int32_t timeout_ms, rs_ctl_handler_fn h, void *ctx)
{
    uint8_t buf[512];
    ssize_t got;
    (void)rs_isotp_poll(&p->isotp, rs_ctl_now_us());
    if (p->has_transport) {
        uint64_t stamp;
        rs_status_t n = rs_transport_read(&p->transport, buf, sizeof buf, timeout_ms, &stamp);
        if (n == RS_ERR_TIMEOUT) {
            return 0;
        }
        if (n <= 0) {
            return n == 0 ? RS_ERR_IO : n;
        }
        got = n;
    } else {
        struct pollfd pfd = {p->in_fd, POLLIN, 0};
        int r = poll(&pfd, 1, timeout_ms);
        if (r == 0 || (r < 0 && errno == EINTR)) {
            return 0;
        }
        if (r < 0 || (pfd.revents & POLLIN) == 0) {
            return RS_ERR_IO;
        }
        got = read(p->in_fd, buf, sizeof buf);
        if (got < 0 && (errno == EAGAIN || errno == EINTR || errno == EIO)) {
            return 0; /* EIO: no host on the pty right now */
        }
        if (got <= 0) {
            return RS_ERR_IO;
        }
    }
    rs_status_t handled = 0;
    uint8_t msg[RS_LINK_MAX_MESSAGE];
    if (p->framing == RS_CTL_COBS) {
        const uint8_t *d = buf;
        size_t left = (size_t)got;
        while (left > 0) {
            rs_status_t n = rs_link_deframer_feed(&p->deframer, &d, &left, msg, sizeof msg);
            if (n > 0 && respond(p, msg, (size_t)n, h, ctx) == RS_OK) {
                handled++;
            }
        }
    } else if (p->framing == RS_CTL_DATAGRAM) {
        if (respond(p, buf, (size_t)got, h, ctx) == RS_OK) {
            handled++;
        }
    } else if (p->framing == RS_CTL_CANFRAME) {
        rs_can_frame_t f;
        if (rs_can_record_decode(buf, (size_t)got, &f) == RS_OK) {
            rs_status_t n = rs_isotp_on_frame(&p->isotp, f.id, f.data, f.len, rs_ctl_now_us(), msg, sizeof msg);
            if (n > 0 && respond(p, msg, (size_t)n, h, ctx) == RS_OK) {
                handled++;
            }
        }
    } else {
        for (ssize_t i = 0; i < got; ++i) {
            char c = (char)buf[i];
            if (c != '\n' && c != '\r') {
                if (p->line_len + 1 < sizeof p->line) {
                    p->line[p->line_len++] = c;
                }
                continue;
            }
            rs_status_t n = canline(p, msg);
            p->line_len = 0;
            if (n > 0 && respond(p, msg, (size_t)n, h, ctx) == RS_OK) {
                handled++;
            }
        }
    }
    (void)rs_isotp_poll(&p->isotp, rs_ctl_now_us());
    return handled;
}

void rs_ctl_close(rs_ctl_port_t *p)
{
    if (p->has_transport) {
        rs_transport_close(&p->transport);
    }
    if (p->keep_fd >= 0) {
        close(p->keep_fd);
    }
    if (p->in_fd > 2) {
        close(p->in_fd);
    }
    memset(p, 0, sizeof *p);
    p->in_fd = p->out_fd = p->keep_fd = -1;
}
