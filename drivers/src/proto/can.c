/* CAN frame records, candump lines and ISO-TP (docs/protocols/can.md). OS-free. */
#include "rsdrv/rs_can.h"

#include <string.h>

int rs_can_len_valid(uint8_t flags, uint8_t len)
{
    if (!(flags & RS_CAN_FD)) {
        return len <= 8;
    }
    return len <= 8 || len == 12 || len == 16 || len == 20 || len == 24 || len == 32 || len == 48 ||
           len == 64;
}

static int frame_valid(const rs_can_frame_t *f)
{
    if (f->flags & ~(uint8_t)(RS_CAN_EXT | RS_CAN_RTR | RS_CAN_FD | RS_CAN_BRS | RS_CAN_ESI)) {
        return 0;
    }
    if ((f->flags & RS_CAN_FD) && (f->flags & RS_CAN_RTR)) {
        return 0;
    }
    if (!(f->flags & RS_CAN_FD) && (f->flags & (RS_CAN_BRS | RS_CAN_ESI))) {
        return 0;
    }
    if (f->id > ((f->flags & RS_CAN_EXT) ? 0x1FFFFFFFu : 0x7FFu)) {
        return 0;
    }
    return rs_can_len_valid(f->flags, f->len);
}

rs_status_t rs_can_record_encode(const rs_can_frame_t *f, uint8_t *out, size_t cap)
{
    RS_VERIFY(f && out && frame_valid(f), RS_ERR_INVALID_ARG);
    RS_VERIFY(cap >= RS_CAN_RECORD_HEADER + f->len, RS_ERR_CAPACITY);
    rs_put_le32(out, f->id);
    out[4] = f->flags;
    out[5] = f->len;
    memcpy(out + RS_CAN_RECORD_HEADER, f->data, f->len);
    return (rs_status_t)(RS_CAN_RECORD_HEADER + f->len);
}

rs_status_t rs_can_record_decode(const uint8_t *rec, size_t n, rs_can_frame_t *f)
{
    RS_VERIFY(rec && f, RS_ERR_INVALID_ARG);
    RS_VERIFY(n >= RS_CAN_RECORD_HEADER, RS_ERR_TRUNCATED);
    rs_can_frame_t g;
    memset(&g, 0, sizeof g);
    g.id = rs_le32(rec);
    g.flags = rec[4];
    g.len = rec[5];
    RS_VERIFY(g.len <= 64, RS_ERR_PARSE);
    RS_VERIFY(n == RS_CAN_RECORD_HEADER + g.len, RS_ERR_TRUNCATED);
    RS_VERIFY(frame_valid(&g), RS_ERR_PARSE);
    memcpy(g.data, rec + RS_CAN_RECORD_HEADER, g.len);
    *f = g;
    return RS_OK;
}

/* ---- candump ---- */

static int hexval(char c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

rs_status_t rs_candump_parse_line(const char *line, size_t n, rs_can_frame_t *f, uint64_t *stamp_us,
                                  char *iface, size_t iface_cap)
{
    RS_VERIFY(line && f && stamp_us, RS_ERR_INVALID_ARG);
    size_t i = 0;
    while (i < n && (line[i] == ' ' || line[i] == '\t')) {
        i++;
    }
    RS_VERIFY(i < n && line[i] == '(', RS_ERR_PARSE);
    i++;
    uint64_t sec = 0;
    uint32_t digits = 0;
    while (i < n && line[i] >= '0' && line[i] <= '9') {
        RS_VERIFY(digits < 12, RS_ERR_PARSE);
        sec = sec * 10u + (uint64_t)(line[i] - '0');
        digits++;
        i++;
    }
    RS_VERIFY(digits > 0 && i < n && line[i] == '.', RS_ERR_PARSE);
    i++;
    uint64_t usec = 0;
    digits = 0;
    while (i < n && line[i] >= '0' && line[i] <= '9') {
        RS_VERIFY(digits < 6, RS_ERR_PARSE); /* candump writes exactly six digits */
        usec = usec * 10u + (uint64_t)(line[i] - '0');
        digits++;
        i++;
    }
    RS_VERIFY(digits == 6 && i < n && line[i] == ')', RS_ERR_PARSE);
    i++;
    RS_VERIFY(i < n && line[i] == ' ', RS_ERR_PARSE);
    while (i < n && line[i] == ' ') {
        i++;
    }
    size_t if_start = i;
    while (i < n && line[i] != ' ') {
        RS_VERIFY(line[i] > ' ' && line[i] < 0x7F, RS_ERR_PARSE); /* interface names are printable */
        i++;
    }
    size_t if_len = i - if_start;
    RS_VERIFY(if_len > 0 && if_len <= 16, RS_ERR_PARSE);
    while (i < n && line[i] == ' ') {
        i++;
    }
    /* identifier: 3 hex digits = 11 bit, 8 = 29 bit */
    size_t id_start = i;
    uint32_t id = 0;
    while (i < n && hexval(line[i]) >= 0) {
        id = (id << 4) | (uint32_t)hexval(line[i]);
        i++;
        RS_VERIFY(i - id_start <= 8, RS_ERR_PARSE);
    }
    size_t id_len = i - id_start;
    RS_VERIFY((id_len == 3 || id_len == 8) && i < n && line[i] == '#', RS_ERR_PARSE);
    i++;
    rs_can_frame_t g;
    memset(&g, 0, sizeof g);
    g.id = id;
    if (id_len == 8) {
        g.flags |= RS_CAN_EXT;
    }
    size_t max_len = 8;
    if (i < n && line[i] == '#') {
        i++;
        RS_VERIFY(i < n && hexval(line[i]) >= 0, RS_ERR_PARSE);
        int fl = hexval(line[i]);
        i++;
        g.flags |= RS_CAN_FD;
        if (fl & 1) {
            g.flags |= RS_CAN_BRS;
        }
        if (fl & 2) {
            g.flags |= RS_CAN_ESI;
        }
        max_len = 64;
    } else if (i < n && (line[i] == 'R' || line[i] == 'r')) {
        i++;
        g.flags |= RS_CAN_RTR;
        if (i + 1 < n && line[i] == '_' ) {
            /* classic raw DLC: length of the RTR request */
            RS_VERIFY(hexval(line[i + 1]) >= 0 && hexval(line[i + 1]) <= 8, RS_ERR_PARSE);
            g.len = (uint8_t)hexval(line[i + 1]);
            i += 2;
        } else if (i < n && line[i] >= '0' && line[i] <= '8') {
            g.len = (uint8_t)(line[i] - '0');
            i++;
        }
        max_len = 0;
    }
    if (max_len > 0) {
        while (i + 1 < n && hexval(line[i]) >= 0 && hexval(line[i + 1]) >= 0) {
            RS_VERIFY(g.len < max_len, RS_ERR_PARSE);
            g.data[g.len++] = (uint8_t)(hexval(line[i]) << 4 | hexval(line[i + 1]));
            i += 2;
            if (i < n && line[i] == '.') {
                i++; /* candump -x style byte separators */
            }
        }
        if (i + 1 < n && line[i] == '_' && !(g.flags & RS_CAN_FD)) {
            i += 2; /* raw DLC > 8 on classic CAN: the data length is what counts */
        }
    }
    while (i < n && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r' || line[i] == '\n')) {
        i++;
    }
    /* candump -l may append " R" / " T" (rx/tx direction) */
    if (i < n && (line[i] == 'R' || line[i] == 'T')) {
        i++;
        while (i < n && (line[i] == ' ' || line[i] == '\r' || line[i] == '\n')) {
            i++;
        }
    }
    RS_VERIFY(i == n, RS_ERR_PARSE);
    RS_VERIFY(frame_valid(&g), RS_ERR_PARSE);
    *f = g;
    *stamp_us = sec * 1000000u + usec;
    if (iface && iface_cap > 0) {
        size_t k = if_len < iface_cap - 1 ? if_len : iface_cap - 1;
        memcpy(iface, line + if_start, k);
        iface[k] = '\0';
    }
    return RS_OK;
}

static char hexd(uint32_t v) { return "0123456789ABCDEF"[v & 0xF]; }

rs_status_t rs_candump_format_line(const rs_can_frame_t *f, uint64_t stamp_us, const char *iface,
                                   char *out, size_t cap)
{
    RS_VERIFY(f && iface && out && frame_valid(f), RS_ERR_INVALID_ARG);
    size_t iflen = strlen(iface);
    RS_VERIFY(iflen > 0 && iflen <= 16, RS_ERR_INVALID_ARG);
    RS_VERIFY(cap >= 200, RS_ERR_CAPACITY);
    size_t k = 0;
    char num[24];
    uint64_t sec = stamp_us / 1000000u;
    uint32_t usec = (uint32_t)(stamp_us % 1000000u);
    size_t nd = 0;
    do {
        num[nd++] = (char)('0' + sec % 10u);
        sec /= 10u;
    } while (sec && nd < sizeof num);
    out[k++] = '(';
    while (nd) {
        out[k++] = num[--nd];
    }
    out[k++] = '.';
    for (int d = 5; d >= 0; d--) {
        uint32_t p = 1;
        for (int j = 0; j < d; j++) {
            p *= 10u;
        }
        out[k++] = (char)('0' + (usec / p) % 10u);
    }
    out[k++] = ')';
    out[k++] = ' ';
    memcpy(out + k, iface, iflen);
    k += iflen;
    out[k++] = ' ';
    int digits = (f->flags & RS_CAN_EXT) ? 8 : 3;
    for (int d = digits - 1; d >= 0; d--) {
        out[k++] = hexd(f->id >> (4 * d));
    }
    out[k++] = '#';
    if (f->flags & RS_CAN_FD) {
        out[k++] = '#';
        out[k++] = hexd(4u | ((f->flags & RS_CAN_BRS) ? 1u : 0u) | ((f->flags & RS_CAN_ESI) ? 2u : 0u)); /* FDF|ESI|BRS */
    } else if (f->flags & RS_CAN_RTR) {
        out[k++] = 'R';
        if (f->len) {
            out[k++] = (char)('0' + f->len); /* the requested length, as can-utils prints it */
        }
    }
    if (!(f->flags & RS_CAN_RTR)) {
        for (uint32_t j = 0; j < f->len; j++) {
            out[k++] = hexd(f->data[j] >> 4);
            out[k++] = hexd(f->data[j]);
        }
    }
    out[k++] = '\n';
    out[k] = '\0';
    return (rs_status_t)k;
}

/* ---- ISO-TP ---- */

void rs_isotp_sniff_init(rs_isotp_sniff_t *rx, uint32_t rx_id, uint8_t rx_ext)
{
    memset(rx, 0, sizeof *rx);
    rx->rx_id = rx_id;
    rx->rx_ext = rx_ext ? 1u : 0u;
}

rs_status_t rs_isotp_sniff_feed(rs_isotp_sniff_t *rx, const rs_can_frame_t *f)
{
    RS_VERIFY(rx && f, RS_ERR_INVALID_ARG);
    rx->stats.frames_in++;
    rx->ready_len = 0;
    if (f->id != rx->rx_id || (uint8_t)((f->flags & RS_CAN_EXT) ? 1u : 0u) != rx->rx_ext ||
        (f->flags & RS_CAN_RTR) || f->len == 0) {
        rx->stats.frames_ignored++;
        return 0;
    }
    const uint8_t *d = f->data;
    uint8_t pci = d[0] >> 4;
    if (pci == 0) { /* single frame */
        uint32_t n = d[0] & 0xFu;
        uint32_t off = 1;
        if (n == 0 && (f->flags & RS_CAN_FD) && f->len >= 2) {
            n = d[1]; /* FD escape: length in byte 1 */
            off = 2;
        }
        if (n == 0 || off + n > f->len) {
            rx->stats.length_errors++;
            return 0;
        }
        if (rx->expected) {
            rx->stats.aborted++;
        }
        rx->expected = 0;
        memcpy(rx->buf, d + off, n);
        rx->ready_len = n;
        rx->stats.pdus_out++;
        return (rs_status_t)n;
    }
    if (pci == 1) { /* first frame */
        uint32_t n = ((uint32_t)(d[0] & 0xFu) << 8) | (f->len >= 2 ? d[1] : 0u);
        uint32_t off = 2;
        if (f->len < 2) {
            rx->stats.length_errors++;
            return 0;
        }
        if (n == 0 && f->len >= 6) {
            n = ((uint32_t)d[2] << 24) | ((uint32_t)d[3] << 16) | ((uint32_t)d[4] << 8) | d[5];
            off = 6;
        }
        uint32_t chunk = f->len - off;
        if (n <= chunk || n > RS_ISOTP_SNIFF_MAX_PDU) {
            rx->stats.length_errors++;
            rx->expected = 0;
            return 0;
        }
        if (rx->expected) {
            rx->stats.aborted++;
        }
        memcpy(rx->buf, d + off, chunk);
        rx->expected = n;
        rx->got = chunk;
        rx->next_sn = 1;
        return 0;
    }
    if (pci == 2) { /* consecutive frame */
        if (!rx->expected || (d[0] & 0xFu) != rx->next_sn) {
            rx->stats.sequence_errors++;
            rx->expected = 0;
            return 0;
        }
        uint32_t chunk = (uint32_t)f->len - 1u;
        if (chunk > rx->expected - rx->got) {
            chunk = rx->expected - rx->got; /* the rest is padding */
        }
        memcpy(rx->buf + rx->got, d + 1, chunk);
        rx->got += chunk;
        rx->next_sn = (uint8_t)((rx->next_sn + 1u) & 0xFu);
        if (rx->got == rx->expected) {
            rx->ready_len = rx->expected;
            rx->expected = 0;
            rx->stats.pdus_out++;
            return (rs_status_t)rx->ready_len;
        }
        return 0;
    }
    rx->stats.frames_ignored++; /* flow control belongs to the other direction */
    return 0;
}

rs_status_t rs_can_isotp_segment(const uint8_t *pdu, size_t len, uint32_t tx_id, uint8_t tx_ext,
                             rs_can_emit_fn emit, void *ctx)
{
    RS_VERIFY(pdu && emit && len > 0 && len <= RS_ISOTP_SNIFF_MAX_PDU, RS_ERR_INVALID_ARG);
    rs_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = tx_id;
    f.flags = tx_ext ? RS_CAN_EXT : 0;
    if (len <= 7) {
        f.data[0] = (uint8_t)len;
        memcpy(f.data + 1, pdu, len);
        f.len = (uint8_t)(len + 1);
        return emit(ctx, &f);
    }
    f.data[0] = (uint8_t)(0x10u | (len >> 8));
    f.data[1] = (uint8_t)len;
    memcpy(f.data + 2, pdu, 6);
    f.len = 8;
    rs_status_t st = emit(ctx, &f);
    size_t off = 6;
    uint8_t sn = 1;
    while (st >= 0 && off < len) {
        size_t chunk = len - off < 7 ? len - off : 7;
        f.data[0] = (uint8_t)(0x20u | sn);
        memcpy(f.data + 1, pdu + off, chunk);
        f.len = (uint8_t)(chunk + 1);
        st = emit(ctx, &f);
        off += chunk;
        sn = (uint8_t)((sn + 1u) & 0xFu);
    }
    return st < 0 ? st : RS_OK;
}
