/* Runs inside the QEMU VM (tests/hil/can_vm.sh): puts the kernel slcan line discipline on a serial
 * port, so the port becomes a SocketCAN interface, as a USB-CAN adapter speaking the slcan ASCII
 * protocol would. Prints the interface name, then holds the port open (closing it detaches the
 * discipline) until killed.
 *   slcan_attach /dev/ttyS1 [baud]
 */
#ifndef _DEFAULT_SOURCE
#define _DEFAULT_SOURCE /* cfmakeraw, cfsetspeed */
#endif
#include <fcntl.h>
#include <linux/tty.h>
#include <net/if.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#ifndef N_SLCAN
#define N_SLCAN 17
#endif
#ifndef SIOCGIFNAME
#define SIOCGIFNAME 0x8910
#endif

static speed_t baud_const(long baud)
{
    switch (baud) {
    case 9600: return B9600;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    default: return 0;
    }
}

int main(int argc, char **argv)
{
    if (argc < 2) {
        fprintf(stderr, "usage: slcan_attach TTY [baud]\n");
        return 2;
    }
    speed_t speed = baud_const(argc > 2 ? strtol(argv[2], NULL, 10) : 115200);
    if (speed == 0) {
        fprintf(stderr, "slcan_attach: unsupported baud %s\n", argv[2]);
        return 2;
    }
    int fd = open(argv[1], O_RDWR | O_NOCTTY);
    if (fd < 0) {
        perror(argv[1]);
        return 1;
    }
    struct termios tio;
    if (tcgetattr(fd, &tio) != 0) {
        perror("tcgetattr");
        return 1;
    }
    cfmakeraw(&tio);
    cfsetspeed(&tio, speed);
    tio.c_cflag |= CLOCAL | CREAD;
    tio.c_cflag &= (tcflag_t)~CRTSCTS;
    if (tcsetattr(fd, TCSANOW, &tio) != 0) {
        perror("tcsetattr");
        return 1;
    }
    int ldisc = N_SLCAN;
    if (ioctl(fd, TIOCSETD, &ldisc) != 0) {
        perror("TIOCSETD N_SLCAN (is slcan.ko loaded?)");
        return 1;
    }
    char name[IFNAMSIZ + 1];
    memset(name, 0, sizeof name);
    if (ioctl(fd, SIOCGIFNAME, name) != 0) {
        perror("SIOCGIFNAME");
        return 1;
    }
    printf("%s\n", name);
    fflush(stdout);
    for (;;) {
        pause();
    }
}
