/* Log reader, I/O: opening (plain or gzip), reading and tokenising lines, numbers, errors and
 * warnings. See log_reader.c for the two passes and rshost/log_reader.h for the contract. */
#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "log_reader_internal.h"

/* ---------------------------------------------------------------- small helpers */

void rs_logr_set_err(rs_log_error_t *err, uint32_t line, const char *fmt, ...)
{
    if (err == NULL) {
        return;
    }
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->message, sizeof err->message, fmt, ap);
    va_end(ap);
    err->line_number = line;
}

void rs_logr_emit_warning(rs_log_t *log, const char *msg)
{
    log->stats.warnings++;
    if (log->opts.quiet) {
        return;
    }
    if (log->opts.warn != NULL) {
        log->opts.warn(log->opts.warn_context, msg);
    } else {
        fprintf(stderr, "%s\n", msg);
    }
}

int rs_logr_parse_double(const char *s, double *v)
{
    char *end = NULL;
    errno = 0;
    double d = strtod(s, &end);
    if (end == s || *end != '\0') {
        return 0;
    }
    *v = d;
    return 1;
}

int rs_logr_parse_u32(const char *s, uint32_t *v)
{
    if (!isdigit((unsigned char)s[0])) {
        return 0;
    }
    char *end = NULL;
    errno = 0;
    unsigned long long u = strtoull(s, &end, 10);
    if (*end != '\0' || errno != 0 || u > UINT32_MAX) {
        return 0;
    }
    *v = (uint32_t)u;
    return 1;
}

double rs_logr_wrap_angle(double a)
{
    while (a > RS_PI) a -= 2.0 * RS_PI;
    while (a < -RS_PI) a += 2.0 * RS_PI;
    return a;
}

int rs_logr_grow(void **buf, uint32_t *cap, uint32_t need, size_t elem)
{
    if (need <= *cap) {
        return 1;
    }
    uint32_t n = *cap ? *cap : 64u;
    while (n < need) {
        n *= 2u;
    }
    void *p = realloc(*buf, (size_t)n * elem);
    if (p == NULL) {
        return 0;
    }
    *buf = p;
    *cap = n;
    return 1;
}

/* ---------------------------------------------------------------- reading lines */

/* 1: a line in log->line (newline and CR stripped), 0: end, -1: read error, -2: out of memory. */
int rs_logr_read_line(rs_log_t *log)
{
    size_t len = 0;
    if (log->line_cap == 0) {
        log->line = malloc(4096);
        if (log->line == NULL) {
            return -2;
        }
        log->line_cap = 4096;
    }
    for (;;) {
        if (gzgets(log->gz, log->line + len, (int)(log->line_cap - len)) == NULL) {
            int errnum = Z_OK;
            gzerror(log->gz, &errnum);
            if (errnum != Z_OK && errnum != Z_STREAM_END) {
                return -1;
            }
            if (len == 0) {
                return 0;
            }
            break;
        }
        len += strlen(log->line + len);
        if (len > 0 && log->line[len - 1] == '\n') {
            break;
        }
        if (len + 1 < log->line_cap) {
            break; /* stopped short of the buffer without a newline: the last line of the file */
        }
        size_t ncap = log->line_cap * 2;
        char *p = realloc(log->line, ncap);
        if (p == NULL) {
            return -2;
        }
        log->line = p;
        log->line_cap = ncap;
    }
    while (len > 0 && (log->line[len - 1] == '\n' || log->line[len - 1] == '\r')) {
        log->line[--len] = '\0';
    }
    log->cur_line++;
    return 1;
}

/* Splits log->line in place; returns the token count or -1 when out of memory. */
int64_t rs_logr_tokenize(rs_log_t *log)
{
    uint32_t n = 0;
    char *p = log->line;
    for (;;) {
        while (*p == ' ' || *p == '\t') p++;
        if (*p == '\0') {
            break;
        }
        if (!rs_logr_grow((void **)&log->tok, &log->tok_cap, n + 1u, sizeof(char *))) {
            return -1;
        }
        log->tok[n++] = p;
        while (*p != '\0' && *p != ' ' && *p != '\t') p++;
        if (*p == '\0') {
            break;
        }
        *p++ = '\0';
    }
    return n;
}

/* ---------------------------------------------------------------- beams and numbers */

int rs_logr_ensure_beams(rs_log_t *log, uint32_t n)
{
    if (n <= log->beam_cap) {
        return 1;
    }
    float *r = realloc(log->ranges, (size_t)n * sizeof(float));
    if (r == NULL) {
        return 0;
    }
    log->ranges = r;
    float *a = realloc(log->amps, (size_t)n * sizeof(float));
    if (a == NULL) {
        return 0;
    }
    log->amps = a;
    log->beam_cap = n;
    return 1;
}

/* Ranges from tokens tok[first..first+n) scaled by `scale` into log->ranges. */
int rs_logr_parse_ranges(rs_log_t *log, uint32_t first, uint32_t n, double scale, rs_log_parsed_t *out)
{
    for (uint32_t i = 0; i < n; i++) {
        double v;
        if (!rs_logr_parse_double(log->tok[first + i], &v)) {
            snprintf(out->why, sizeof out->why, "range %u '%.20s' is not a number", i, log->tok[first + i]);
            return 0;
        }
        if (!isfinite(v) || v < 0.0) {
            out->invalid_ranges++;
            log->ranges[i] = NAN;
        } else {
            log->ranges[i] = (float)(v * scale);
        }
    }
    return 1;
}

enum rs_log_kind rs_logr_count_check(uint32_t ntok, uint32_t need, const char *what, rs_log_parsed_t *out)
{
    if (ntok < need) {
        snprintf(out->why, sizeof out->why, "%s truncated: %u tokens, %u needed", what, ntok, need);
        return K_TRUNCATED;
    }
    snprintf(out->why, sizeof out->why, "%s beam count does not match: %u tokens, %u expected", what,
             ntok, need);
    return K_MISMATCH;
}

/* ---------------------------------------------------------------- opening */

rs_status_t rs_logr_open_stream(rs_log_t *log, rs_log_error_t *err)
{
    FILE *f = fopen(log->path, "rb");
    if (f == NULL) {
        rs_logr_set_err(err, 0, "%s: cannot open: %s", log->path, strerror(errno));
        return RS_ERR_IO;
    }
    unsigned char magic[2] = {0, 0};
    size_t got = fread(magic, 1, 2, f);
    fclose(f);
    log->stats.compressed = got == 2 && magic[0] == 0x1f && magic[1] == 0x8b;
    /* gzopen reads plain files transparently; the magic decides what we report. */
    log->gz = gzopen(log->path, "rb");
    if (log->gz == NULL) {
        rs_logr_set_err(err, 0, "%s: cannot open", log->path);
        return RS_ERR_IO;
    }
    gzbuffer(log->gz, 1u << 16);
    log->cur_line = 0;
    return RS_OK;
}
