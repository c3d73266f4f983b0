#!/usr/bin/env python3
"""Writes rs_golden.h: golden captures built from the public wire specs (docs/protocols/), by
encoders written here independently of the C parsers, with the values each must decode to.

Run: python3 drivers/golden/make_golden.py > drivers/golden/rs_golden.h
"""
import struct


def crc8_4d(data: bytes) -> int:
    crc = 0
    for b in data:
        crc ^= b
        for _ in range(8):
            crc = ((crc << 1) ^ 0x4D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc


def crc32(data: bytes) -> int:
    import zlib
    return zlib.crc32(data) & 0xFFFFFFFF


def crc16_ccitt(data: bytes) -> int:
    crc = 0xFFFF
    for b in data:
        crc ^= b << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
    return crc


def ld06_packet(speed, start_cdeg, end_cdeg, dists, ts):
    body = struct.pack("<BBHH", 0x54, 0x2C, speed, start_cdeg)
    for d in dists:
        body += struct.pack("<HB", d, 200)
    body += struct.pack("<HH", end_cdeg, ts)
    return body + bytes([crc8_4d(body)])


def ld06():
    # 10 Hz (3600 deg/s), 1 deg per point; the third packet's start wraps: one scan of 24 beams.
    p1 = ld06_packet(3600, 30000, 31100, [1000 + 10 * i for i in range(12)], 100)
    p2 = ld06_packet(3600, 32000, 33100, [2000 + 10 * i for i in range(12)], 103)
    p3 = ld06_packet(3600, 1000, 2100, [3000 + 10 * i for i in range(12)], 109)
    return [p1, p2, p3]


def rplidar_std():
    desc = bytes([0xA5, 0x5A, 0x05, 0x00, 0x00, 0x40, 0x81])
    nodes = []
    # node k: angle 90 + k deg, distance 1000 + 100 k mm; S on node 0 and node 4 (a new turn).
    for k in range(6):
        s = 1 if k in (0, 4) else 0
        b0 = (15 << 2) | (s | ((1 - s) << 1))
        q6 = int((90 + k) * 64)
        nodes.append(struct.pack("<BHH", b0, (q6 << 1) | 1, (1000 + 100 * k) * 4))
    return [desc] + nodes


def rplidar_capsule(start_deg, new_scan, dist_mm):
    q6 = int(start_deg * 64) | (0x8000 if new_scan else 0)
    body = struct.pack("<H", q6)
    for c in range(16):
        d1 = (dist_mm + 2 * c) * 4
        d2 = (dist_mm + 2 * c + 1) * 4
        body += struct.pack("<HHB", d1 & 0xFFFC, d2 & 0xFFFC, 0)
    chk = 0
    for b in body:
        chk ^= b
    return bytes([0xA0 | (chk & 0xF), 0x50 | (chk >> 4)]) + body


def rplidar_exp():
    desc = bytes([0xA5, 0x5A, 0x54, 0x00, 0x00, 0x40, 0x82])
    return [desc, rplidar_capsule(300, True, 1000), rplidar_capsule(340, False, 2000),
            rplidar_capsule(20, False, 3000)]


def yd_packet(ct, fsa_deg, lsa_deg, samples):
    fsa = (int(fsa_deg * 64) << 1) | 1
    lsa = (int(lsa_deg * 64) << 1) | 1
    words = [0x55AA, ct | (len(samples) << 8), fsa, lsa] + samples
    cs = 0
    for w in words:
        cs ^= w
    return struct.pack("<HBBHHH", 0x55AA, ct, len(samples), fsa, lsa, cs) + b"".join(
        struct.pack("<H", s) for s in samples)


def ydlidar():
    # The protocol document's example start packet (CS 0x54AB), two data packets, another start.
    doc = bytes([0xAA, 0x55, 0x01, 0x01, 0x53, 0xAE, 0x53, 0xAE, 0xAB, 0x54, 0x00, 0x00])
    assert yd_packet(1, (0xAE53 >> 1) / 64, (0xAE53 >> 1) / 64, [0]) == doc
    d1 = yd_packet(0, 10.0, 12.0, [4000, 4400, 4800])   # 1000, 1100, 1200 mm
    d2 = yd_packet(0, 14.0, 16.0, [8000, 8400, 8800])
    return [doc, d1, d2, doc]


def tf03():
    recs = []
    for cm, st in ((1000, 10000), (250, 800), (0, 0)):
        data = struct.pack("<HH", cm, st) + bytes(4)
        recs.append(struct.pack("<IBB", 0x003, 0, 8) + data)
    recs.append(struct.pack("<IBB", 0x3003, 0x01, 2) + b"\x01\x02")  # another node: ignored
    return recs


def canscan():
    n = 20
    ranges = [500 + 25 * i for i in range(n)]
    pdu = b"RS" + struct.pack("<BBHHIhh", 1, 0, 7, n, 123456, -10000, 10000) + b"".join(
        struct.pack("<H", r) for r in ranges)
    pdu += struct.pack("<H", crc16_ccitt(pdu))
    frames = [bytes([0x10 | (len(pdu) >> 8), len(pdu) & 0xFF]) + pdu[:6]]
    off, sn = 6, 1
    while off < len(pdu):
        frames.append(bytes([0x20 | sn]) + pdu[off:off + 7])
        off += 7
        sn = (sn + 1) & 0xF
    recs = [struct.pack("<IBB", 0x3E0, 0, len(f)) + f for f in frames]
    fc = bytes([0x30, 0, 0])
    recs.insert(1, struct.pack("<IBB", 0x3E8, 0, len(fc)) + fc)  # receiver's flow control
    return recs, pdu


def itof():
    w, h = 8, 6
    hdr = b"RSTF" + struct.pack("<BBHHHIQIII", 1, 40, w, h, 1, 42, 5_000_000,
                                int(4.0 * 256), int(3.5 * 256), int(2.5 * 256))
    hdr += struct.pack("<I", crc32(hdr))
    payload = b""
    for v in range(h):
        for u in range(w):
            depth = 1000 if u in (4, 5) else 2000  # columns 4-5: a nearer post
            amp = 500
            if u == 2:
                amp = 5                          # below the amplitude threshold: dropped
            if u == 6 and v == 2:
                depth = 0                        # invalid pixel, the rows below still see 2 m
            payload += struct.pack("<HH", depth, amp)
    s1 = s2 = 0
    for (w,) in struct.iter_unpack("<I", payload):
        s1 = (s1 + w) & 0xFFFFFFFF
        s2 = (s2 + s1) & 0xFFFFFFFF
    frame = hdr + payload + struct.pack("<II", s1, s2)
    return [frame[i:i + 64] for i in range(0, len(frame), 64)]


def carray(name, data):
    out = [f"static const uint8_t {name}[{len(data)}] = {{"]
    for i in range(0, len(data), 16):
        out.append("    " + ", ".join(f"0x{b:02X}" for b in data[i:i + 16]) + ",")
    out.append("};")
    return "\n".join(out)


def units(name, parts):
    return f"static const uint16_t {name}[{len(parts)}] = {{{', '.join(str(len(p)) for p in parts)}}};"


def main():
    print("/* Generated by drivers/golden/make_golden.py from the public wire specs; do not edit. */")
    print("#ifndef RSDRV_GOLDEN_H\n#define RSDRV_GOLDEN_H\n#include <stddef.h>\n#include <stdint.h>\n")
    print("typedef struct rs_golden {\n    const char *name;\n    const char *sensor;\n    uint32_t unit;"
          "\n    const uint8_t *bytes;\n    size_t len;\n    const uint16_t *unit_lens; /* record sizes */"
          "\n    size_t num_units;\n    uint32_t packets;     /* checksummed packets in the capture */"
          "\n    uint32_t scans;       /* scans it must decode to */\n    uint32_t beams;       /* beams of the first scan */"
          "\n    uint32_t checked;     /* 1: every single-bit flip is detectable by a checksum */\n} rs_golden_t;\n")
    sets = [
        ("ld06", "ld06", 0, ld06(), 3, 1, 24, 1),
        ("rplidar", "rplidar", 0, rplidar_std(), 6, 1, 4, 0),
        ("rplidar_express", "rplidar_express", 0, rplidar_exp(), 3, 1, 48, 1),
        ("ydlidar", "ydlidar_x4", 0, ydlidar(), 4, 1, 7, 1),
        ("tf03", "tf03_can", 1, tf03(), 3, 3, 1, 0),
        ("canscan", "canscan", 1, canscan()[0], 1, 1, 20, 0),
        ("itof", "itof", 2, itof(), 1, 1, 8, 1),
    ]
    for name, *_rest in sets:
        parts = _rest[2]
        print(carray(f"golden_{name}_bytes", b"".join(parts)))
        print(units(f"golden_{name}_units", parts))
    print("\nstatic const rs_golden_t rs_goldens[] = {")
    for name, sensor, unit, parts, packets, scans, beams, checked in sets:
        print(f'    {{"{name}", "{sensor}", {unit}, golden_{name}_bytes, sizeof golden_{name}_bytes, '
              f'golden_{name}_units, {len(parts)}, {packets}, {scans}, {beams}, {checked}}},')
    print("};\n#define RS_NUM_GOLDENS (sizeof rs_goldens / sizeof rs_goldens[0])\n")
    pdu = canscan()[1]
    print(carray("golden_canscan_pdu", pdu))
    print("\n#endif")


main()
