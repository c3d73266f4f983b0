/*
 * The control port of rangeslamd and rs_profile_tool serve: where profile-link messages come in.
 *   pty://[?framing=can]          a new pseudo-terminal; its slave path is printed for the host
 *   stdio://[?framing=can]        stdin / stdout (pipes in tests)
 *   any rs_transport URL          serial://, usb://, can://, loop:// (drivers/ transports)
 * framing: stream ports carry COBS frames (rs_link_frame.h); framing=can carries CAN frames as
 * text lines "ID#HEXDATA" (for bridging a CAN bus, e.g. python-can's virtual bus, in tests);
 * transports with CAN-frame units run ISO-TP (rs_isotp.h), datagram units carry one message.
 */
#ifndef RSRT_CTL_PORT_H
#define RSRT_CTL_PORT_H

#include "rangeslam/rs_types.h"
#include "rsdrv/rs_isotp.h"
#include "rsdrv/rs_link_frame.h"
#include "rsdrv/rs_transport.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum rs_ctl_framing { RS_CTL_COBS = 0, RS_CTL_CANLINE = 1, RS_CTL_CANFRAME = 2, RS_CTL_DATAGRAM = 3 } rs_ctl_framing_t;

/* Handles one request; FILLS rsp and returns its length (0: no response). */
typedef rs_status_t (*rs_ctl_handler_fn)(void *context, const uint8_t *req, size_t len, uint64_t now_us,
                                         uint8_t *rsp, size_t cap);

typedef struct rs_ctl_port {
    int in_fd;  /* fd ports (pty, stdio); -1 for transports */
    int out_fd;
    int keep_fd; /* our own slave fd: the pty stays up while hosts come and go */
    char pty_path[128];
    rs_transport_t transport;
    int has_transport;
    rs_ctl_framing_t framing;
    rs_link_deframer_t deframer;
    rs_isotp_t isotp;
    char line[256];
    size_t line_len;
    uint32_t can_tx_id;
    uint32_t can_rx_id;
    uint64_t messages;
} rs_ctl_port_t;

/* Opens the port named by url. txid / rxid are the ISO-TP ids the device sends / receives on
 * (defaults 0x7E8 / 0x7E0; the host's can:// spells them the same from its side): on a can://
 * URL that names them the kernel's ISO-TP socket carries the messages, without them raw frames
 * go through rs_isotp on the defaults; framing=can ports use them too. Returns RS_OK or
 * RS_ERR_PARSE / RS_ERR_IO / transport errors. */
rs_status_t rs_ctl_open(rs_ctl_port_t *port, const char *url);

/* Waits up to timeout_ms for input, handles every complete request through handler and sends
 * the responses. Returns the number of requests handled, 0 on timeout, RS_ERR_IO when the port
 * is gone (stdin closed). */
rs_status_t rs_ctl_poll(rs_ctl_port_t *port, int32_t timeout_ms, rs_ctl_handler_fn handler, void *context);

void rs_ctl_close(rs_ctl_port_t *port);

/* Monotonic microseconds. */
uint64_t rs_ctl_now_us(void);

#ifdef __cplusplus
}
#endif

#endif /* RSRT_CTL_PORT_H */
