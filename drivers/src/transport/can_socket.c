/* can:// — SocketCAN raw (classic and FD) and ISO-TP sockets. The only file that includes
 * linux/can.h. Raw reads deliver one frame record (rs_can.h); ISO-TP reads one PDU. */
#include <errno.h>
#include <linux/can.h>
#include <linux/can/isotp.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include "host.h"
#include "rsdrv/rs_can.h"

typedef struct can_ctx {
    int fd;
    int fd_frames;
    int isotp;
} can_ctx_t;

/* txid / rxid: the ISO-TP ids this side sends and receives on, the host's spelling too
 * (host_tools/src/rangeslam/profiles/transports.py); isotp_tx / isotp_rx are their old names,
 * still accepted. Both spellings with different values are an error. */
static rs_status_t id_param(const rs_url_t *url, const char *key, const char *old, uint32_t *out)
{
    uint32_t a, b;
    RS_VERIFY(rs_url_param_u32(url, key, 0xFFFFFFFFu, &a) == RS_OK, RS_ERR_PARSE);
    RS_VERIFY(rs_url_param_u32(url, old, 0xFFFFFFFFu, &b) == RS_OK, RS_ERR_PARSE);
    RS_VERIFY(a == 0xFFFFFFFFu || b == 0xFFFFFFFFu || a == b, RS_ERR_PARSE);
    *out = a != 0xFFFFFFFFu ? a : b;
    return RS_OK;
}

static rs_status_t can_open(rs_transport_t *t, const rs_url_t *url)
{
    uint32_t fd_on, rx_id, tx_id;
    RS_VERIFY(url->path[0] && strlen(url->path) < IFNAMSIZ, RS_ERR_PARSE);
    RS_VERIFY(rs_url_param_u32(url, "fd", 0, &fd_on) == RS_OK, RS_ERR_PARSE);
    RS_VERIFY(id_param(url, "rxid", "isotp_rx", &rx_id) == RS_OK, RS_ERR_PARSE);
    RS_VERIFY(id_param(url, "txid", "isotp_tx", &tx_id) == RS_OK, RS_ERR_PARSE);
    /* the host names python-can's backend; SocketCAN is the one this side has */
    const char *iface = rs_url_param(url, "interface");
    RS_VERIFY(iface == NULL || strcmp(iface, "socketcan") == 0, RS_ERR_UNSUPPORTED);
    int isotp = rx_id != 0xFFFFFFFFu || tx_id != 0xFFFFFFFFu;
    RS_VERIFY(!isotp || (rx_id <= 0x7FF && tx_id <= 0x7FF), RS_ERR_PARSE);
    can_ctx_t *c = calloc(1, sizeof *c);
    RS_VERIFY(c, RS_ERR_NO_MEMORY);
    c->fd = -1;
    t->ctx = c;
    t->unit = isotp ? RS_UNIT_DATAGRAM : RS_UNIT_CAN_FRAME;
    c->isotp = isotp;
    c->fd = isotp ? socket(PF_CAN, SOCK_DGRAM | SOCK_CLOEXEC, CAN_ISOTP)
                  : socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
    if (c->fd < 0) {
        return (errno == EAFNOSUPPORT || errno == EPROTONOSUPPORT) ? RS_ERR_UNSUPPORTED : RS_ERR_IO;
    }
    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    memcpy(ifr.ifr_name, url->path, strlen(url->path));
    if (ioctl(c->fd, SIOCGIFINDEX, &ifr) != 0) {
        return RS_ERR_NOT_FOUND;
    }
    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    if (isotp) {
        addr.can_addr.tp.rx_id = rx_id;
        addr.can_addr.tp.tx_id = tx_id;
    } else if (fd_on) {
        int on = 1;
        if (setsockopt(c->fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &on, sizeof on) != 0) {
            return RS_ERR_UNSUPPORTED;
        }
        c->fd_frames = 1;
    }
    if (bind(c->fd, (struct sockaddr *)&addr, sizeof addr) != 0) {
        return RS_ERR_IO;
    }
    return RS_OK;
}

static rs_status_t can_read(rs_transport_t *t, uint8_t *buf, size_t cap, int32_t timeout_ms, uint64_t *stamp_us)
{
    can_ctx_t *c = t->ctx;
    rs_status_t ready = rs_host_wait_readable(c->fd, timeout_ms, NULL);
    if (ready != RS_OK) {
        return ready;
    }
    if (c->isotp) {
        uint8_t pdu[RS_ISOTP_SNIFF_MAX_PDU];
        ssize_t n = read(c->fd, pdu, sizeof pdu);
        *stamp_us = rs_host_now_us();
        if (n < 0) {
            return RS_ERR_IO;
        }
        RS_VERIFY((size_t)n <= cap, RS_ERR_CAPACITY);
        memcpy(buf, pdu, (size_t)n);
        return (rs_status_t)n;
    }
    struct canfd_frame k;
    ssize_t n = read(c->fd, &k, sizeof k);
    *stamp_us = rs_host_now_us();
    if (n != (ssize_t)CAN_MTU && n != (ssize_t)CANFD_MTU) {
        return RS_ERR_IO;
    }
    if (k.can_id & CAN_ERR_FLAG) {
        return RS_ERR_TIMEOUT; /* error frames are not data; the caller just reads again */
    }
    rs_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.flags = (uint8_t)(((k.can_id & CAN_EFF_FLAG) ? RS_CAN_EXT : 0) | ((k.can_id & CAN_RTR_FLAG) ? RS_CAN_RTR : 0));
    f.id = k.can_id & ((k.can_id & CAN_EFF_FLAG) ? CAN_EFF_MASK : CAN_SFF_MASK);
    if (n == (ssize_t)CANFD_MTU) {
        f.flags |= RS_CAN_FD;
        f.flags |= (k.flags & CANFD_BRS) ? RS_CAN_BRS : 0;
        f.flags |= (k.flags & CANFD_ESI) ? RS_CAN_ESI : 0;
        f.flags &= (uint8_t)~RS_CAN_RTR;
    }
    f.len = k.len;
    if (f.len > 64 || !rs_can_len_valid(f.flags, f.len)) {
        return RS_ERR_IO;
    }
    memcpy(f.data, k.data, f.len);
    return rs_can_record_encode(&f, buf, cap);
}

static rs_status_t can_write(rs_transport_t *t, const uint8_t *buf, size_t len)
{
    can_ctx_t *c = t->ctx;
    if (c->isotp) {
        ssize_t n = write(c->fd, buf, len);
        return n == (ssize_t)len ? (rs_status_t)len : RS_ERR_IO;
    }
    rs_can_frame_t f;
    RS_VERIFY(rs_can_record_decode(buf, len, &f) == RS_OK, RS_ERR_INVALID_ARG);
    RS_VERIFY(!(f.flags & RS_CAN_FD) || c->fd_frames, RS_ERR_UNSUPPORTED);
    struct canfd_frame k;
    memset(&k, 0, sizeof k);
    k.can_id = f.id | ((f.flags & RS_CAN_EXT) ? CAN_EFF_FLAG : 0) | ((f.flags & RS_CAN_RTR) ? CAN_RTR_FLAG : 0);
    k.len = f.len;
    memcpy(k.data, f.data, f.len);
    size_t mtu = CAN_MTU;
    if (f.flags & RS_CAN_FD) {
        k.flags = (uint8_t)(((f.flags & RS_CAN_BRS) ? CANFD_BRS : 0) | ((f.flags & RS_CAN_ESI) ? CANFD_ESI : 0));
        mtu = CANFD_MTU;
    }
    ssize_t n = write(c->fd, &k, mtu);
    return n == (ssize_t)mtu ? (rs_status_t)len : RS_ERR_IO;
}

static void can_close(rs_transport_t *t)
{
    can_ctx_t *c = t->ctx;
    if (c) {
        if (c->fd >= 0) {
            close(c->fd);
        }
        free(c);
    }
    t->ctx = NULL;
}

const rs_transport_ops_t rs_can_ops = {
    .scheme = "can", .open = can_open, .read = can_read, .write = can_write, .close = can_close,
};
