#include "rshost/posegraph_io.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct vertex_rec {
    uint32_t id;
    uint32_t line;
    rs_pose2_t pose;
} vertex_rec_t;

typedef struct edge_rec {
    uint32_t from_id, to_id;
    uint32_t line;
    rs_pg_edge_t edge;
} edge_rec_t;

typedef struct parse_state {
    vertex_rec_t *v;
    size_t nv, cap_v;
    edge_rec_t *e;
    size_t ne, cap_e;
    int has_fix;
    uint32_t fix_id, fix_line;
    char *err;
    size_t err_len;
} parse_state_t;

static rs_status_t fail(parse_state_t *ps, rs_status_t st, uint32_t line, const char *fmt, ...)
{
    if (ps->err != NULL && ps->err_len > 0) {
        int k = line > 0 ? snprintf(ps->err, ps->err_len, "line %u: ", (unsigned)line) : 0;
        if (k < 0) k = 0;
        if ((size_t)k < ps->err_len) {
            va_list ap;
            va_start(ap, fmt);
            vsnprintf(ps->err + k, ps->err_len - (size_t)k, fmt, ap);
            va_end(ap);
        }
    }
    return st;
}

#define MAX_FIELDS 16

/* Splits one line into at most MAX_FIELDS + 1 tokens (the extra one detects too many). */
static size_t split(const char *p, const char *end, const char **tok, size_t *tlen)
{
    size_t n = 0;
    while (p < end && n <= MAX_FIELDS) {
        while (p < end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\v' || *p == '\f')) p++;
        if (p >= end) break;
        tok[n] = p;
        while (p < end && !(*p == ' ' || *p == '\t' || *p == '\r' || *p == '\v' || *p == '\f')) p++;
        tlen[n] = (size_t)(p - tok[n]);
        n++;
    }
    return n;
}

static int tok_is(const char *t, size_t len, const char *word)
{
    return strlen(word) == len && memcmp(t, word, len) == 0;
}

static int parse_double(const char *t, size_t len, double *out)
{
    char buf[64];
    if (len == 0 || len >= sizeof(buf)) return 0;
    memcpy(buf, t, len);
    buf[len] = '\0';
    char *endp = NULL;
    errno = 0;
    double v = strtod(buf, &endp);
    if (endp != buf + len || !isfinite(v)) return 0;
    *out = v;
    return 1;
}

static int parse_id(const char *t, size_t len, uint32_t *out)
{
    if (len == 0 || len > 10) return 0;
    uint64_t v = 0;
    for (size_t i = 0; i < len; i++) {
        if (t[i] < '0' || t[i] > '9') return 0;
        v = v * 10u + (uint64_t)(t[i] - '0');
    }
    if (v >= UINT32_MAX) return 0;
    *out = (uint32_t)v;
    return 1;
}

static int grow(void **buf, size_t *cap, size_t need, size_t elem)
{
    if (need <= *cap) return 1;
    size_t nc = *cap ? *cap * 2u : 256u;
    while (nc < need) nc *= 2u;
    void *nb = realloc(*buf, nc * elem);
    if (nb == NULL) return 0;
    *buf = nb;
    *cap = nc;
    return 1;
}

static rs_status_t parse_line(parse_state_t *ps, rs_posegraph_t *g, rs_posegraph_format_t format,
                              const char **tok, const size_t *tlen, size_t n, uint32_t line)
{
    int is_vertex_g2o = tok_is(tok[0], tlen[0], "VERTEX_SE2");
    int is_vertex_toro = tok_is(tok[0], tlen[0], "VERTEX2");
    int is_edge_g2o = tok_is(tok[0], tlen[0], "EDGE_SE2");
    int is_edge_toro = tok_is(tok[0], tlen[0], "EDGE2");
    int is_fix = tok_is(tok[0], tlen[0], "FIX");
    int is_equiv = tok_is(tok[0], tlen[0], "EQUIV");
    int g2o_tag = is_vertex_g2o || is_edge_g2o || is_fix;
    int toro_tag = is_vertex_toro || is_edge_toro || is_equiv;
    if (!g2o_tag && !toro_tag) {
        return fail(ps, RS_ERR_PARSE, line, "unknown record '%.*s' (expected VERTEX_SE2, EDGE_SE2, FIX, "
                    "VERTEX2, EDGE2 or EQUIV)", (int)(tlen[0] > 40 ? 40 : tlen[0]), tok[0]);
    }
    if ((format == RS_POSEGRAPH_G2O && !g2o_tag) || (format == RS_POSEGRAPH_TORO && !toro_tag)) {
        return fail(ps, RS_ERR_PARSE, line, "'%.*s' is not a %s record", (int)tlen[0], tok[0],
                    format == RS_POSEGRAPH_G2O ? "g2o" : "TORO");
    }
    if (g2o_tag) g->num_g2o_records++; else g->num_toro_records++;
    const char *tag = is_vertex_g2o ? "VERTEX_SE2" : is_vertex_toro ? "VERTEX2" : is_edge_g2o ? "EDGE_SE2"
                    : is_edge_toro ? "EDGE2" : is_fix ? "FIX" : "EQUIV";
    size_t want = (is_vertex_g2o || is_vertex_toro) ? 4u : (is_edge_g2o || is_edge_toro) ? 11u
                : is_fix ? 1u : 2u;
    if (n - 1u != want) {
        return fail(ps, RS_ERR_PARSE, line, "%s needs %zu fields after the tag, found %s%zu", tag, want,
                    n > MAX_FIELDS ? "more than " : "", n - 1u);
    }
    if (is_equiv) {
        uint32_t a, b;
        if (!parse_id(tok[1], tlen[1], &a) || !parse_id(tok[2], tlen[2], &b)) {
            return fail(ps, RS_ERR_PARSE, line, "EQUIV ids must be non-negative integers");
        }
        g->skipped_lines++;
        return RS_OK;
    }
    if (is_fix) {
        uint32_t id;
        if (!parse_id(tok[1], tlen[1], &id)) {
            return fail(ps, RS_ERR_PARSE, line, "FIX id must be a non-negative integer");
        }
        if (ps->has_fix && id != ps->fix_id) {
            return fail(ps, RS_ERR_PARSE, line, "a second fixed vertex (%u after %u, line %u): only one "
                        "is supported", (unsigned)id, (unsigned)ps->fix_id, (unsigned)ps->fix_line);
        }
        ps->has_fix = 1;
        ps->fix_id = id;
        ps->fix_line = line;
        return RS_OK;
    }
    double num[11];
    uint32_t id0, id1 = 0;
    if (!parse_id(tok[1], tlen[1], &id0)) {
        return fail(ps, RS_ERR_PARSE, line, "%s: vertex id '%.*s' is not a non-negative integer", tag,
                    (int)(tlen[1] > 40 ? 40 : tlen[1]), tok[1]);
    }
    size_t first_num = 2;
    if (is_edge_g2o || is_edge_toro) {
        if (!parse_id(tok[2], tlen[2], &id1)) {
            return fail(ps, RS_ERR_PARSE, line, "%s: vertex id '%.*s' is not a non-negative integer", tag,
                        (int)(tlen[2] > 40 ? 40 : tlen[2]), tok[2]);
        }
        first_num = 3;
    }
    for (size_t i = first_num; i < n; i++) {
        if (!parse_double(tok[i], tlen[i], &num[i - first_num])) {
            return fail(ps, RS_ERR_PARSE, line, "%s: field %zu '%.*s' is not a finite number", tag, i,
                        (int)(tlen[i] > 40 ? 40 : tlen[i]), tok[i]);
        }
    }
    if (is_vertex_g2o || is_vertex_toro) {
        if (!grow((void **)&ps->v, &ps->cap_v, ps->nv + 1u, sizeof(vertex_rec_t))) {
            return fail(ps, RS_ERR_NO_MEMORY, line, "out of memory");
        }
        vertex_rec_t *v = &ps->v[ps->nv++];
        v->id = id0;
        v->line = line;
        v->pose.x_m = num[0];
        v->pose.y_m = num[1];
        v->pose.yaw_rad = num[2];
        return RS_OK;
    }
    if (id0 == id1) {
        return fail(ps, RS_ERR_PARSE, line, "%s connects vertex %u to itself", tag, (unsigned)id0);
    }
    if (!grow((void **)&ps->e, &ps->cap_e, ps->ne + 1u, sizeof(edge_rec_t))) {
        return fail(ps, RS_ERR_NO_MEMORY, line, "out of memory");
    }
    edge_rec_t *e = &ps->e[ps->ne++];
    memset(e, 0, sizeof(*e));
    e->from_id = id0;
    e->to_id = id1;
    e->line = line;
    e->edge.dx_m = num[0];
    e->edge.dy_m = num[1];
    e->edge.dyaw_rad = num[2];
    double *I = e->edge.info; /* xx, xy, xt, yy, yt, tt */
    if (is_edge_g2o) {        /* I11 I12 I13 I22 I23 I33 */
        I[0] = num[3]; I[1] = num[4]; I[2] = num[5]; I[3] = num[6]; I[4] = num[7]; I[5] = num[8];
    } else {                  /* I11 I12 I22 I33 I13 I23 */
        I[0] = num[3]; I[1] = num[4]; I[3] = num[5]; I[5] = num[6]; I[2] = num[7]; I[4] = num[8];
    }
    return RS_OK;
}

static int cmp_vertex(const void *a, const void *b)
{
    const vertex_rec_t *x = a, *y = b;
    if (x->id != y->id) return x->id < y->id ? -1 : 1;
    return x->line < y->line ? -1 : (x->line > y->line);
}

static int find_pose(const rs_posegraph_t *g, uint32_t id, uint32_t *index)
{
    uint32_t lo = 0, hi = g->num_poses;
    while (lo < hi) {
        uint32_t mid = lo + (hi - lo) / 2u;
        if (g->vertex_ids[mid] < id) lo = mid + 1u; else hi = mid;
    }
    if (lo < g->num_poses && g->vertex_ids[lo] == id) {
        *index = lo;
        return 1;
    }
    return 0;
}

static rs_status_t finish(parse_state_t *ps, rs_posegraph_t *g)
{
    if (ps->nv == 0) {
        return fail(ps, RS_ERR_PARSE, 0, "no vertices (VERTEX_SE2 or VERTEX2 records)");
    }
    if (ps->nv >= UINT32_MAX || ps->ne >= UINT32_MAX) {
        return fail(ps, RS_ERR_PARSE, 0, "too many records");
    }
    qsort(ps->v, ps->nv, sizeof(vertex_rec_t), cmp_vertex);
    for (size_t i = 1; i < ps->nv; i++) {
        if (ps->v[i].id == ps->v[i - 1u].id) {
            return fail(ps, RS_ERR_PARSE, ps->v[i].line, "vertex %u already defined on line %u",
                        (unsigned)ps->v[i].id, (unsigned)ps->v[i - 1u].line);
        }
    }
    g->num_poses = (uint32_t)ps->nv;
    g->poses = malloc(sizeof(rs_pose2_t) * ps->nv);
    g->vertex_ids = malloc(sizeof(uint32_t) * ps->nv);
    g->edges = malloc(sizeof(rs_pg_edge_t) * (ps->ne > 0 ? ps->ne : 1u));
    if (g->poses == NULL || g->vertex_ids == NULL || g->edges == NULL) {
        return fail(ps, RS_ERR_NO_MEMORY, 0, "out of memory");
    }
    for (size_t i = 0; i < ps->nv; i++) {
        g->poses[i] = ps->v[i].pose;
        g->vertex_ids[i] = ps->v[i].id;
    }
    g->fixed_index = 0;
    if (ps->has_fix && !find_pose(g, ps->fix_id, &g->fixed_index)) {
        return fail(ps, RS_ERR_PARSE, ps->fix_line, "FIX names vertex %u, which is not defined",
                    (unsigned)ps->fix_id);
    }
    for (size_t i = 0; i < ps->ne; i++) {
        edge_rec_t *r = &ps->e[i];
        uint32_t a, b;
        if (!find_pose(g, r->from_id, &a) || !find_pose(g, r->to_id, &b)) {
            return fail(ps, RS_ERR_PARSE, r->line, "edge names vertex %u, which is not defined",
                        (unsigned)(find_pose(g, r->from_id, &a) ? r->to_id : r->from_id));
        }
        r->edge.from = a;
        r->edge.to = b;
        r->edge.robust = 0;
        if (rs_pgsolve_check_edge(&r->edge, g->num_poses) != RS_OK) {
            return fail(ps, RS_ERR_PARSE, r->line,
                        "information matrix is not positive semi-definite");
        }
        g->edges[i] = r->edge;
    }
    g->num_edges = (uint32_t)ps->ne;
    return RS_OK;
}

rs_status_t rs_posegraph_parse(const char *text, size_t len, rs_posegraph_format_t format,
                               rs_posegraph_t *out, char *err, size_t err_len)
{
    if (out == NULL || (text == NULL && len > 0)) return RS_ERR_INVALID_ARG;
    memset(out, 0, sizeof(*out));
    if (err != NULL && err_len > 0) err[0] = '\0';
    parse_state_t ps;
    memset(&ps, 0, sizeof(ps));
    ps.err = err;
    ps.err_len = err_len;
    rs_status_t st = RS_OK;
    const char *p = text, *end = text + len;
    uint32_t line = 0;
    while (st == RS_OK && p < end) {
        const char *eol = memchr(p, '\n', (size_t)(end - p));
        if (eol == NULL) eol = end;
        line++;
        const char *tok[MAX_FIELDS + 1];
        size_t tlen[MAX_FIELDS + 1];
        size_t n = split(p, eol, tok, tlen);
        if (n > 0 && tok[0][0] != '#') {
            st = parse_line(&ps, out, format, tok, tlen, n, line);
        }
        p = eol + 1;
    }
    if (st == RS_OK) {
        st = finish(&ps, out);
    }
    free(ps.v);
    free(ps.e);
    if (st != RS_OK) {
        rs_posegraph_free(out);
    }
    return st;
}

rs_status_t rs_posegraph_read(const char *path, rs_posegraph_format_t format, rs_posegraph_t *out,
                              char *err, size_t err_len)
{
    if (path == NULL || out == NULL) return RS_ERR_INVALID_ARG;
    memset(out, 0, sizeof(*out));
    FILE *fp = fopen(path, "rb");
    if (fp == NULL) {
        if (err != NULL && err_len > 0) snprintf(err, err_len, "%s: %s", path, strerror(errno));
        return RS_ERR_IO;
    }
    char *buf = NULL;
    size_t len = 0, cap = 0;
    for (;;) {
        if (!grow((void **)&buf, &cap, len + 65536u, 1u)) {
            fclose(fp);
            free(buf);
            if (err != NULL && err_len > 0) snprintf(err, err_len, "%s: out of memory", path);
            return RS_ERR_NO_MEMORY;
        }
        size_t got = fread(buf + len, 1u, cap - len, fp);
        len += got;
        if (got == 0) break;
    }
    int read_error = ferror(fp);
    fclose(fp);
    if (read_error) {
        free(buf);
        if (err != NULL && err_len > 0) snprintf(err, err_len, "%s: read error", path);
        return RS_ERR_IO;
    }
    char msg[256];
    rs_status_t st = rs_posegraph_parse(buf, len, format, out, msg, sizeof(msg));
    free(buf);
    if (st != RS_OK && err != NULL && err_len > 0) {
        snprintf(err, err_len, "%s:%s%s", path, strncmp(msg, "line ", 5) == 0 ? "" : " ",
                 strncmp(msg, "line ", 5) == 0 ? msg + 5 : msg);
    }
    return st;
}

void rs_posegraph_free(rs_posegraph_t *g)
{
    if (g == NULL) return;
    free(g->poses);
    free(g->vertex_ids);
    free(g->edges);
    memset(g, 0, sizeof(*g));
}

uint32_t rs_posegraph_mark_robust(rs_posegraph_t *g, rs_posegraph_robust_t which)
{
    uint32_t count = 0;
    for (uint32_t i = 0; i < g->num_edges; i++) {
        rs_pg_edge_t *e = &g->edges[i];
        uint32_t a = g->vertex_ids[e->from], b = g->vertex_ids[e->to];
        int odometry = (a > b ? a - b : b - a) == 1u;
        e->robust = which == RS_POSEGRAPH_ROBUST_ALL || (which == RS_POSEGRAPH_ROBUST_LOOPS && !odometry);
        count += e->robust;
    }
    return count;
}

rs_status_t rs_posegraph_write_g2o(const char *path, const rs_posegraph_t *g,
                                   const rs_pose2_t *poses, char *err, size_t err_len)
{
    if (path == NULL || g == NULL) return RS_ERR_INVALID_ARG;
    const rs_pose2_t *p = poses != NULL ? poses : g->poses;
    FILE *fp = fopen(path, "w");
    if (fp == NULL) {
        if (err != NULL && err_len > 0) snprintf(err, err_len, "%s: %s", path, strerror(errno));
        return RS_ERR_IO;
    }
    for (uint32_t i = 0; i < g->num_poses; i++) {
        fprintf(fp, "VERTEX_SE2 %u %.17g %.17g %.17g\n", (unsigned)g->vertex_ids[i], p[i].x_m, p[i].y_m,
                p[i].yaw_rad);
    }
    if (g->fixed_index != 0) {
        fprintf(fp, "FIX %u\n", (unsigned)g->vertex_ids[g->fixed_index]);
    }
    for (uint32_t i = 0; i < g->num_edges; i++) {
        const rs_pg_edge_t *e = &g->edges[i];
        fprintf(fp, "EDGE_SE2 %u %u %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n",
                (unsigned)g->vertex_ids[e->from], (unsigned)g->vertex_ids[e->to], e->dx_m, e->dy_m,
                e->dyaw_rad, e->info[0], e->info[1], e->info[2], e->info[3], e->info[4], e->info[5]);
    }
    int bad = ferror(fp);
    bad |= fclose(fp) != 0;
    if (bad) {
        if (err != NULL && err_len > 0) snprintf(err, err_len, "%s: write error", path);
        return RS_ERR_IO;
    }
    return RS_OK;
}

rs_status_t rs_posegraph_format_from_name(const char *name, rs_posegraph_format_t *format)
{
    if (name == NULL || format == NULL) return RS_ERR_INVALID_ARG;
    if (strcmp(name, "auto") == 0) *format = RS_POSEGRAPH_AUTO;
    else if (strcmp(name, "g2o") == 0) *format = RS_POSEGRAPH_G2O;
    else if (strcmp(name, "toro") == 0) *format = RS_POSEGRAPH_TORO;
    else return RS_ERR_NOT_FOUND;
    return RS_OK;
}
