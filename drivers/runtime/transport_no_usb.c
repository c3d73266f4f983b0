/* For builds without libusb (cross builds): usb:// answers "backend not built". */
#include "rsdrv/rs_transport.h"

static rs_status_t no_usb_open(rs_transport_t *t, const rs_url_t *url)
{
    (void)t;
    (void)url;
    return RS_ERR_UNSUPPORTED;
}

static void no_usb_close(rs_transport_t *t) { (void)t; }

const rs_transport_ops_t rs_usb_ops = {"usb", no_usb_open, NULL, NULL, no_usb_close};
