/* Any baud rate through termios2 + BOTHER (Linux). asm/termbits.h redefines struct termios, so
 * it lives here, away from termios.h (serial.c). */
#include <asm/termbits.h>
#include <errno.h>
#include <sys/ioctl.h>

#include "host.h"

rs_status_t rs_serial_set_baud_any(int fd, uint32_t baud)
{
    struct termios2 t;
    if (ioctl(fd, TCGETS2, &t) != 0) {
        return RS_ERR_IO;
    }
    t.c_cflag &= ~(tcflag_t)CBAUD;
    t.c_cflag |= BOTHER;
    t.c_ispeed = baud;
    t.c_ospeed = baud;
    if (ioctl(fd, TCSETS2, &t) != 0) {
        return RS_ERR_IO;
    }
    return RS_OK;
}
