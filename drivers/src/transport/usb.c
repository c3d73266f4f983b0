/* usb:// — libusb-1.0 bulk endpoints; one transfer per read. The only file that includes libusb.h. */
#include <libusb-1.0/libusb.h>
#include <stdio.h>
#include <stdlib.h>

#include "host.h"

typedef struct usb_ctx {
    libusb_context *lib;
    libusb_device_handle *dev;
    uint32_t iface;
    uint8_t ep_in, ep_out;
    uint32_t xfer;     /* bytes requested per IN transfer (a replay must be recorded with it) */
    int claimed;
} usb_ctx_t;

static rs_status_t usb_open(rs_transport_t *t, const rs_url_t *url)
{
    unsigned vid = 0, pid = 0;
    char tail;
    RS_VERIFY(sscanf(url->path, "%4x:%4x%c", &vid, &pid, &tail) == 2, RS_ERR_PARSE);
    uint32_t ep_in, ep_out, xfer, iface;
    RS_VERIFY(rs_url_param_u32(url, "ep_in", 0x81, &ep_in) == RS_OK && (ep_in & 0x80u) && ep_in <= 0x8F,
              RS_ERR_PARSE);
    RS_VERIFY(rs_url_param_u32(url, "ep_out", 0x02, &ep_out) == RS_OK && ep_out <= 0x0F, RS_ERR_PARSE);
    RS_VERIFY(rs_url_param_u32(url, "xfer", 16384, &xfer) == RS_OK && xfer > 0 && xfer <= (1u << 20),
              RS_ERR_PARSE);
    RS_VERIFY(rs_url_param_u32(url, "iface", 0, &iface) == RS_OK && iface < 32, RS_ERR_PARSE);
    usb_ctx_t *c = calloc(1, sizeof *c);
    RS_VERIFY(c, RS_ERR_NO_MEMORY);
    t->ctx = c;
    t->unit = RS_UNIT_DATAGRAM;
    c->ep_in = (uint8_t)ep_in;
    c->ep_out = (uint8_t)ep_out;
    c->xfer = xfer;
    c->iface = iface;
    if (libusb_init(&c->lib) != 0) {
        c->lib = NULL;
        return RS_ERR_IO;
    }
    c->dev = libusb_open_device_with_vid_pid(c->lib, (uint16_t)vid, (uint16_t)pid);
    if (!c->dev) {
        return RS_ERR_NOT_FOUND;
    }
    /* Only detach a driver that is really bound: auto-detach fails on replayed devices. */
    if (libusb_kernel_driver_active(c->dev, (int)iface) == 1) {
        (void)libusb_detach_kernel_driver(c->dev, (int)iface);
    }
    if (libusb_claim_interface(c->dev, (int)iface) != 0) {
        return RS_ERR_IO;
    }
    c->claimed = 1;
    return RS_OK;
}

static rs_status_t usb_read(rs_transport_t *t, uint8_t *buf, size_t cap, int32_t timeout_ms, uint64_t *stamp_us)
{
    usb_ctx_t *c = t->ctx;
    RS_VERIFY(cap >= c->xfer, RS_ERR_CAPACITY);
    int got = 0;
    /* libusb: timeout 0 means unlimited; a negative timeout asks for the same. */
    unsigned to = timeout_ms < 0 ? 0u : (timeout_ms == 0 ? 1u : (unsigned)timeout_ms);
    int r = libusb_bulk_transfer(c->dev, c->ep_in, buf, (int)c->xfer, &got, to);
    *stamp_us = rs_host_now_us();
    if (r == LIBUSB_ERROR_TIMEOUT && got == 0) {
        return RS_ERR_TIMEOUT;
    }
    if (r == LIBUSB_ERROR_NO_DEVICE) {
        return 0;
    }
    if (r != 0 && got == 0) {
        return RS_ERR_IO;
    }
    return (rs_status_t)got;
}

static rs_status_t usb_write(rs_transport_t *t, const uint8_t *buf, size_t len)
{
    usb_ctx_t *c = t->ctx;
    int done = 0;
    int r = libusb_bulk_transfer(c->dev, c->ep_out, (uint8_t *)buf, (int)len, &done, 1000);
    if (r != 0 || (size_t)done != len) {
        return RS_ERR_IO;
    }
    return (rs_status_t)len;
}

static void usb_close(rs_transport_t *t)
{
    usb_ctx_t *c = t->ctx;
    if (c) {
        if (c->claimed) {
            (void)libusb_release_interface(c->dev, (int)c->iface);
        }
        if (c->dev) {
            libusb_close(c->dev);
        }
        if (c->lib) {
            libusb_exit(c->lib);
        }
        free(c);
    }
    t->ctx = NULL;
}

const rs_transport_ops_t rs_usb_ops = {
    .scheme = "usb", .open = usb_open, .read = usb_read, .write = usb_write, .close = usb_close,
};
