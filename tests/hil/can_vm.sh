#!/bin/bash
# SocketCAN HIL in a QEMU (TCG) VM with a Debian kernel: vcan + can-isotp, the rangeslam CAN
# backend and parsers inside, a `candump -L` capture brought back and decoded on the host.
#   can_vm.sh build OUT TESTBIN   assemble OUT/vmlinuz and OUT/initramfs.cpio.gz
#   can_vm.sh run OUT DECODER     boot, check the in-VM results, decode the capture with DECODER
#   can_vm.sh build-profile OUT RANGESLAMD SLCAN_ATTACH
#                                 assemble OUT/initramfs-profile.cpio.gz: rangeslamd serving its profile
#                                 link over kernel ISO-TP on the slcan interface (can0) that the slcan line
#                                 discipline makes of the VM's second serial port;
#                                 tests/hil/can_profile_push.py boots it and pushes from the host
# Exit 0 = pass, 1 = fail, 77 = this machine cannot run it (the message says why).
set -euo pipefail
cmd=$1; out=$2
tag=hil-can; [ "$cmd" = build-profile ] && tag=hil-can-profile
skip() { echo "$tag: SKIPPED: $*"; exit 77; }

find_kernel() {
    local k
    k=$(ls /boot/vmlinuz-* 2>/dev/null | sort -V | tail -1 || true)
    if [ -n "$k" ] && [ -r "$k" ]; then
        KVER=${k#/boot/vmlinuz-}
        if [ -d /lib/modules/$KVER/kernel/net/can ]; then
            KIMG=$k; KMOD=/lib/modules/$KVER/kernel; return 0
        fi
    fi
    # No usable installed kernel: unpack the Debian package into OUT (no install hooks).
    if [ ! -d "$out/kx/lib/modules" ]; then
        command -v apt-get >/dev/null || return 1
        pkg=$(apt-cache depends linux-image-amd64 2>/dev/null | awk '/Depends: linux-image-/{print $2; exit}')
        [ -n "$pkg" ] || return 1
        (cd "$out" && apt-get download "$pkg" >/dev/null 2>&1 && dpkg-deb -x "$pkg"_*.deb kx) || return 1
    fi
    KVER=$(ls "$out/kx/lib/modules" | head -1)
    KIMG=$out/kx/boot/vmlinuz-$KVER; KMOD=$out/kx/lib/modules/$KVER/kernel
    [ -r "$KIMG" ]
}

copy_modules() { # root module... (paths under KMOD, no .ko) -> root/mods/NAME.ko
    local root=$1 m f; shift
    for m in "$@"; do
        f=$(ls "$KMOD/$m.ko"* 2>/dev/null | head -1); [ -n "$f" ] || skip "module $m missing in $KMOD"
        case $f in *.xz) xz -dc "$f" > "$root/mods/$(basename "$m").ko";; *) cp "$f" "$root/mods/";; esac
    done
}

copy_with_libs() { # binary -> same path under root, with its shared libraries
    local b=$1 root=$2
    mkdir -p "$root$(dirname "$b")"; cp -L "$b" "$root$b"
    ldd "$b" 2>/dev/null | grep -o '/[^ ]*' | while read -r l; do mkdir -p "$root$(dirname "$l")"; cp -L "$l" "$root$l"; done
}

if [ "$cmd" = build ]; then
    testbin=$3
    mkdir -p "$out"
    for t in busybox cpio gzip candump ip; do command -v $t >/dev/null || skip "$t is not installed (make deps)"; done
    find_kernel || skip "no Debian kernel with CAN modules (apt-get install linux-image-amd64)"
    root=$out/root; rm -rf "$root"; mkdir -p "$root"/{bin,proc,sys,dev,tmp,mods}
    copy_modules "$root" drivers/net/can/dev/can-dev net/can/can net/can/can-raw net/can/can-isotp drivers/net/can/vcan
    copy_with_libs "$(command -v ip)" "$root"; copy_with_libs "$(command -v candump)" "$root"
    copy_with_libs "$testbin" "$root"; cp "$testbin" "$root/can_vm_test"
    cp "$(command -v busybox)" "$root/bin/busybox"   # last: earlier copies may go through busybox links
    for a in sh mount insmod sleep cat echo kill poweroff; do ln -sf busybox "$root/bin/$a"; done
    ip_bin=$(command -v ip); candump_bin=$(command -v candump)
    cat > "$root/init" <<INIT
#!/bin/sh
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev
for m in can-dev can can-raw can-isotp vcan; do insmod /mods/\$m.ko; done
$ip_bin link add dev vcan0 type vcan && $ip_bin link set vcan0 mtu 72 && $ip_bin link set up vcan0
$candump_bin -L vcan0 > /tmp/dump.log & CD=\$!
sleep 0.3
echo "=== TEST BEGIN"; /can_vm_test; echo "=== TEST END rc=\$?"
sleep 0.3; kill \$CD
echo "=== CANDUMP BEGIN"; cat /tmp/dump.log; echo "=== CANDUMP END"
poweroff -f
INIT
    chmod +x "$root/init"
    (cd "$root" && find . | cpio -o -H newc 2>/dev/null | gzip -1 > ../initramfs.cpio.gz)
    cp "$KIMG" "$out/vmlinuz"
    echo "hil-kernel: $out/vmlinuz ($KVER) + $out/initramfs.cpio.gz"
    exit 0
fi

if [ "$cmd" = build-profile ]; then
    daemon=$3; attach=$4
    mkdir -p "$out"
    for t in busybox cpio gzip ip; do command -v $t >/dev/null || skip "$t is not installed (make deps)"; done
    find_kernel || skip "no Debian kernel with CAN modules (apt-get install linux-image-amd64)"
    root=$out/root-profile; rm -rf "$root"; mkdir -p "$root"/{bin,proc,sys,dev,tmp,mods}
    copy_modules "$root" drivers/net/can/dev/can-dev net/can/can net/can/can-raw net/can/can-isotp \
        drivers/net/can/slcan/slcan
    copy_with_libs "$(command -v ip)" "$root"; copy_with_libs "$daemon" "$root"; copy_with_libs "$attach" "$root"
    cp "$daemon" "$root/rangeslamd"; cp "$attach" "$root/slcan_attach"
    cp "$(command -v busybox)" "$root/bin/busybox"
    for a in sh mount insmod sleep cat echo kill poweroff sed; do ln -sf busybox "$root/bin/$a"; done
    ip_bin=$(command -v ip)
    # The daemon's arguments come from the kernel command line (rs_args=...), so the host test
    # chooses the scenario without rebuilding the image.
    cat > "$root/init" <<INIT
#!/bin/sh
mount -t proc proc /proc; mount -t sysfs sys /sys; mount -t devtmpfs dev /dev
for m in can-dev can can-raw can-isotp slcan; do insmod /mods/\$m.ko; done
/slcan_attach /dev/ttyS1 115200 > /tmp/ifname & AT=\$!
n=0; while [ ! -s /tmp/ifname ] && [ \$n -lt 50 ]; do sleep 0.1; n=\$((n+1)); done
IF=\$(cat /tmp/ifname)
$ip_bin link set "\$IF" txqueuelen 1000 && $ip_bin link set "\$IF" up
echo "=== SLCAN \$IF"
ARGS=\$(sed -n 's/.*rs_args=\([^ ]*\).*/\1/p' /proc/cmdline | sed 's/,/ /g')
CTL="can://\$IF?isotp_rx=0x7E0&isotp_tx=0x7E8"
SENSOR="sim://apartment?hz=10&laps=1&pace=0"
/rangeslamd --sensor "\$SENSOR" --control "\$CTL" --state-dir /tmp --map-out /tmp/map \$ARGS
echo "=== DAEMON rc=\$?"
echo "=== CANSTATS rx=\$(cat /sys/class/net/\$IF/statistics/rx_packets) tx=\$(cat /sys/class/net/\$IF/statistics/tx_packets)"
/rangeslamd --sensor "\$SENSOR" --control "\$CTL" --state-dir /tmp --max-scans 1 --status-every 0
echo "=== RESTART rc=\$?"
kill \$AT
poweroff -f
INIT
    chmod +x "$root/init"
    (cd "$root" && find . | cpio -o -H newc 2>/dev/null | gzip -1 > ../initramfs-profile.cpio.gz)
    cmp -s "$KIMG" "$out/vmlinuz" || cp "$KIMG" "$out/vmlinuz"   # hil-can may be booting it
    echo "hil-kernel: $out/vmlinuz ($KVER) + $out/initramfs-profile.cpio.gz"
    exit 0
fi

if [ "$cmd" = run ]; then
    decoder=$3
    command -v qemu-system-x86_64 >/dev/null || skip "qemu-system-x86_64 is not installed (make deps)"
    [ -r "$out/vmlinuz" ] && [ -r "$out/initramfs.cpio.gz" ] || skip "no VM image (make hil-kernel could not build one)"
    log=$out/console.log
    start=$(date +%s)
    timeout 170 qemu-system-x86_64 -accel tcg -m 512 -smp 1 -kernel "$out/vmlinuz" -initrd "$out/initramfs.cpio.gz" \
        -append "console=ttyS0 quiet panic=-1" -nographic -no-reboot -nic none > "$log" 2>&1 || true
    echo "hil-can: VM ran $(( $(date +%s) - start )) s (TCG)"
    sed -n '/=== TEST BEGIN/,/=== TEST END/p' "$log" | tr -d '\r' | grep -aE '^(PASS|FAIL|[0-9]+ passed)' || true
    grep -q "=== TEST END rc=0" "$log" || { echo "hil-can: FAILED (console: $log)"; exit 1; }
    sed -n '/=== CANDUMP BEGIN/,/=== CANDUMP END/p' "$log" | tr -d '\r' | grep '^(' > "$out/vm_candump.log" || true
    frames=$(wc -l < "$out/vm_candump.log")
    # host side: the kernel's capture through our candump replay and parsers
    tf=$("$decoder" --sensor tf03_can --json "$out/vm_candump.log")
    cs=$("$decoder" --sensor canscan --json "$out/vm_candump.log")
    echo "hil-can: candump captured $frames frames; tf03_can: $tf; canscan: $cs"
    echo "$tf" | grep -q '"scans": 2,' || { echo "hil-can: FAILED: expected 2 TF03 readings in the capture"; exit 1; }
    echo "$cs" | grep -q '"scans": 1,' || { echo "hil-can: FAILED: expected 1 ISO-TP scan in the capture"; exit 1; }
    echo "hil-can: PASSED"
    exit 0
fi
echo "usage: can_vm.sh build OUT TESTBIN | run OUT DECODER | build-profile OUT RANGESLAMD SLCAN_ATTACH"; exit 2
