/* Levenberg-Marquardt for 2D pose graphs over a 3x3-block sparse Cholesky (see rs_pgsolve.h). */
#include "rangeslam/rs_pgsolve.h"

#include <math.h>
#include <string.h>

#include "internal/arena.h"
#include "internal/block_chol.h"
#include "internal/mindeg.h"

#define RS_PG_NONE UINT32_MAX
#define RS_PG_MAX_EDGES (1u << 30) /* keeps 2 x max_edges adjacency entries in uint32 */

/* Ceres's LevenbergMarquardtStrategy / TrustRegionMinimizer defaults, so both take the same path. */
#define RS_PG_INITIAL_RADIUS 1e4
#define RS_PG_MAX_RADIUS 1e16
#define RS_PG_MIN_RADIUS 1e-32
#define RS_PG_MIN_DIAGONAL 1e-6
#define RS_PG_MAX_DIAGONAL 1e32
#define RS_PG_MIN_RELATIVE_DECREASE 1e-3

struct rs_pgsolve {
    rs_pgsolve_config_t cfg; /* defaults resolved */
    uint32_t *adj_ptr;       /* max_poses + 1: block graph of the free poses, CSR */
    uint32_t *adj;           /* 2 max_edges */
    uint32_t *perm, *iperm;  /* max_poses: elimination order of the free poses */
    uint32_t *cursor;        /* max_poses */
    uint32_t *up_ptr;        /* max_poses + 1: strict upper triangle of H, permuted, by columns */
    uint32_t *up_row;        /* max_edges */
    uint32_t *edge_slot;     /* max_edges: entry of H(min k, max k) of the edge, NONE if none */
    uint32_t *kidx;          /* max_poses: pose -> permuted variable, NONE for the fixed pose */
    uint32_t *pose_of;       /* max_poses: permuted variable -> pose */
    double *up_val;          /* 9 max_edges */
    double *diag;            /* 9 max_poses: H(k, k) */
    double *damped;          /* 9 max_poses: H(k, k) + D(k) / radius */
    double *grad;            /* 3 max_poses */
    double *step;            /* 3 max_poses */
    rs_pose2_t *backup;      /* max_poses */
    rs_pose2_t *trial;       /* max_poses */
    rs_mindeg_t order;
    rs_bchol_t chol;
};

static int resolve_config(const rs_pgsolve_config_t *in, rs_pgsolve_config_t *out)
{
    if (in == NULL || in->max_poses == 0 || in->max_edges == 0 || in->max_edges >= RS_PG_MAX_EDGES) {
        return 0;
    }
    const double tols[4] = {in->huber_scale, in->function_tolerance, in->gradient_tolerance,
                            in->parameter_tolerance};
    for (int i = 0; i < 4; i++) {
        if (!isfinite(tols[i]) || tols[i] < 0.0) {
            return 0;
        }
    }
    *out = *in;
    if (out->max_iterations == 0) out->max_iterations = 50;
    if (out->huber_scale == 0.0) out->huber_scale = 1.0;
    if (out->function_tolerance == 0.0) out->function_tolerance = 1e-6;
    if (out->gradient_tolerance == 0.0) out->gradient_tolerance = 1e-10;
    if (out->parameter_tolerance == 0.0) out->parameter_tolerance = 1e-8;
    if (out->max_fill_blocks == 0) {
        uint64_t f = 4ull * out->max_edges + 8ull * out->max_poses;
        if (f > UINT32_MAX / 16u) {
            return 0;
        }
        out->max_fill_blocks = (uint32_t)f;
    }
    return 1;
}

/* One code path for measuring and building: every array comes from `a`. */
static rs_status_t carve(rs_arena_t *a, const rs_pgsolve_config_t *cfg, rs_pgsolve_t **out)
{
    rs_pgsolve_t *s = RS_ARENA_NEW(a, rs_pgsolve_t, 1);
    RS_VERIFY(s != NULL, RS_ERR_NO_MEMORY);
    size_t np = cfg->max_poses, ne = cfg->max_edges;
    uint32_t *adj_ptr = RS_ARENA_NEW(a, uint32_t, np + 1u);
    uint32_t *adj = RS_ARENA_NEW(a, uint32_t, 2u * ne);
    uint32_t *perm = RS_ARENA_NEW(a, uint32_t, np);
    uint32_t *iperm = RS_ARENA_NEW(a, uint32_t, np);
    uint32_t *cursor = RS_ARENA_NEW(a, uint32_t, np);
    uint32_t *up_ptr = RS_ARENA_NEW(a, uint32_t, np + 1u);
    uint32_t *up_row = RS_ARENA_NEW(a, uint32_t, ne);
    uint32_t *edge_slot = RS_ARENA_NEW(a, uint32_t, ne);
    uint32_t *kidx = RS_ARENA_NEW(a, uint32_t, np);
    uint32_t *pose_of = RS_ARENA_NEW(a, uint32_t, np);
    double *up_val = RS_ARENA_NEW(a, double, 9u * ne);
    double *diag = RS_ARENA_NEW(a, double, 9u * np);
    double *damped = RS_ARENA_NEW(a, double, 9u * np);
    double *grad = RS_ARENA_NEW(a, double, 3u * np);
    double *step = RS_ARENA_NEW(a, double, 3u * np);
    rs_pose2_t *backup = RS_ARENA_NEW(a, rs_pose2_t, np);
    rs_pose2_t *trial = RS_ARENA_NEW(a, rs_pose2_t, np);
    RS_VERIFY(adj_ptr && adj && perm && iperm && cursor && up_ptr && up_row && edge_slot && kidx &&
                  pose_of && up_val && diag && damped && grad && step && backup && trial,
              RS_ERR_NO_MEMORY);
    rs_mindeg_t order;
    rs_bchol_t chol;
    rs_status_t st = rs_mindeg_reserve(&order, a, cfg->max_poses, 2u * cfg->max_edges);
    RS_VERIFY(st == RS_OK, st);
    st = rs_bchol_reserve(&chol, a, cfg->max_poses, cfg->max_fill_blocks);
    RS_VERIFY(st == RS_OK, st);
    if (a->base != NULL) {
        s->cfg = *cfg;
        s->adj_ptr = adj_ptr;
        s->adj = adj;
        s->perm = perm;
        s->iperm = iperm;
        s->cursor = cursor;
        s->up_ptr = up_ptr;
        s->up_row = up_row;
        s->edge_slot = edge_slot;
        s->kidx = kidx;
        s->pose_of = pose_of;
        s->up_val = up_val;
        s->diag = diag;
        s->damped = damped;
        s->grad = grad;
        s->step = step;
        s->backup = backup;
        s->trial = trial;
        s->order = order;
        s->chol = chol;
        *out = s;
    }
    return RS_OK;
}

size_t rs_pgsolve_mem_required(const rs_pgsolve_config_t *cfg)
{
    rs_pgsolve_config_t c;
    if (!resolve_config(cfg, &c)) {
        return 0;
    }
    rs_arena_t a;
    rs_arena_measure(&a);
    if (carve(&a, &c, NULL) != RS_OK) {
        return 0;
    }
    /* Room to align an arena that does not start on a 16-byte boundary. */
    return a.used + RS_ARENA_ALIGN - 1u;
}

rs_status_t rs_pgsolve_init(rs_pgsolve_t **out, const rs_pgsolve_config_t *cfg, void *arena,
                            size_t arena_bytes)
{
    RS_VERIFY(out != NULL && cfg != NULL && arena != NULL, RS_ERR_INVALID_ARG);
    rs_pgsolve_config_t c;
    RS_VERIFY(resolve_config(cfg, &c), RS_ERR_BAD_CONFIG);
    /* Checked up front so the answer does not depend on the arena's alignment. */
    RS_VERIFY(arena_bytes >= rs_pgsolve_mem_required(cfg), RS_ERR_NO_MEMORY);
    rs_arena_t a;
    rs_arena_init(&a, arena, arena_bytes);
    rs_pgsolve_t *s = NULL;
    rs_status_t st = carve(&a, &c, &s);
    RS_VERIFY(st == RS_OK, st);
    *out = s;
    return RS_OK;
}

/* Ceres's NormalizeAngle: into [-pi, pi); non-finite stays non-finite. */
static double wrap_angle(double a)
{
    const double two_pi = 2.0 * RS_PI;
    return a - two_pi * floor((a + RS_PI) / two_pi);
}

/* Residual e of edge ed between poses pi and pj; FILLS e (3), c and s of yaw_i, and returns
 * e^T information e. */
static double edge_error(const rs_pose2_t *pi, const rs_pose2_t *pj, const rs_pg_edge_t *ed,
                         double e[3], double *c_out, double *s_out, double *dx_out, double *dy_out)
{
    double c = cos(pi->yaw_rad), s = sin(pi->yaw_rad);
    double dx = pj->x_m - pi->x_m, dy = pj->y_m - pi->y_m;
    e[0] = c * dx + s * dy - ed->dx_m;
    e[1] = -s * dx + c * dy - ed->dy_m;
    e[2] = wrap_angle(pj->yaw_rad - pi->yaw_rad - ed->dyaw_rad);
    const double *I = ed->info;
    double q = I[0] * e[0] * e[0] + I[3] * e[1] * e[1] + I[5] * e[2] * e[2] +
               2.0 * (I[1] * e[0] * e[1] + I[2] * e[0] * e[2] + I[4] * e[1] * e[2]);
    *c_out = c;
    *s_out = s;
    *dx_out = dx;
    *dy_out = dy;
    return q;
}

/* rho(q) and rho'(q) of the edge (Huber for robust edges). */
static double edge_loss(double q, uint32_t robust, double scale, double *weight)
{
    double b = scale * scale;
    if (!robust || q <= b) {
        *weight = 1.0;
        return q;
    }
    double r = sqrt(q);
    *weight = scale / r;
    return 2.0 * scale * r - b;
}

double rs_pgsolve_cost(const rs_pose2_t *poses, const rs_pg_edge_t *edges, uint32_t num_edges,
                       double huber_scale)
{
    double sum = 0.0;
    for (uint32_t i = 0; i < num_edges; i++) {
        const rs_pg_edge_t *ed = &edges[i];
        double e[3], c, s, dx, dy, w;
        double q = edge_error(&poses[ed->from], &poses[ed->to], ed, e, &c, &s, &dx, &dy);
        sum += edge_loss(q, ed->robust, huber_scale, &w);
    }
    return 0.5 * sum;
}

/* Positive semi-definite: the principal minors of the correlation matrix are >= 0 (with a small
 * slack for rounding). Working on correlations keeps the test free of overflow for any scale. */
static int info_is_psd(const double *I)
{
    for (int i = 0; i < 6; i++) {
        if (!isfinite(I[i])) return 0;
    }
    const double a = I[0], b = I[1], c = I[2], d = I[3], e = I[4], f = I[5];
    if (a < 0.0 || d < 0.0 || f < 0.0) return 0;
    const double sa = sqrt(a), sd = sqrt(d), sf = sqrt(f);
    /* A zero variance allows no correlation with it. */
    if ((sa == 0.0 && (b != 0.0 || c != 0.0)) || (sd == 0.0 && (b != 0.0 || e != 0.0)) ||
        (sf == 0.0 && (c != 0.0 || e != 0.0))) {
        return 0;
    }
    const double rb = b == 0.0 ? 0.0 : (b / sa) / sd;
    const double rc = c == 0.0 ? 0.0 : (c / sa) / sf;
    const double re = e == 0.0 ? 0.0 : (e / sd) / sf;
    const double tol = 1e-12;
    if (1.0 - rb * rb < -tol || 1.0 - rc * rc < -tol || 1.0 - re * re < -tol) return 0;
    return 1.0 + 2.0 * rb * rc * re - rb * rb - rc * rc - re * re >= -tol;
}

rs_status_t rs_pgsolve_check_edge(const rs_pg_edge_t *edge, uint32_t num_poses)
{
    RS_VERIFY(edge != NULL, RS_ERR_INVALID_ARG);
    RS_VERIFY(edge->from < num_poses && edge->to < num_poses && edge->from != edge->to,
              RS_ERR_INVALID_ARG);
    RS_VERIFY(isfinite(edge->dx_m) && isfinite(edge->dy_m) && isfinite(edge->dyaw_rad),
              RS_ERR_INVALID_ARG);
    RS_VERIFY(info_is_psd(edge->info), RS_ERR_INVALID_ARG);
    return RS_OK;
}

static void sort_u32(uint32_t *v, uint32_t n)
{
    /* Heapsort: O(n log n) for hub nodes with many loop closures, no recursion. */
    if (n < 2) return;
    for (uint32_t start = n / 2; start-- > 0;) {
        for (uint32_t root = start;;) {
            uint32_t child = 2u * root + 1u;
            if (child >= n) break;
            if (child + 1u < n && v[child + 1u] > v[child]) child++;
            if (v[root] >= v[child]) break;
            uint32_t t = v[root]; v[root] = v[child]; v[child] = t;
            root = child;
        }
    }
    for (uint32_t end = n - 1u; end > 0; end--) {
        uint32_t t = v[0]; v[0] = v[end]; v[end] = t;
        for (uint32_t root = 0;;) {
            uint32_t child = 2u * root + 1u;
            if (child >= end) break;
            if (child + 1u < end && v[child + 1u] > v[child]) child++;
            if (v[root] >= v[child]) break;
            t = v[root]; v[root] = v[child]; v[child] = t;
            root = child;
        }
    }
}

/* Block graph, ordering, permuted upper pattern, edge -> entry map and symbolic factorisation. */
static rs_status_t analyze(rs_pgsolve_t *s, uint32_t num_poses, const rs_pg_edge_t *edges,
                           uint32_t num_edges, uint32_t fixed_index)
{
    uint32_t n = num_poses - 1u;
    /* Variable of a pose: the poses in order with the fixed one left out. */
#define VAR_OF(p) ((p) < fixed_index ? (p) : (p) - 1u)
    uint32_t *ptr = s->adj_ptr, *adj = s->adj, *cur = s->cursor;
    memset(ptr, 0, sizeof(uint32_t) * (n + 1u));
    for (uint32_t i = 0; i < num_edges; i++) {
        uint32_t a = edges[i].from, b = edges[i].to;
        if (a != fixed_index && b != fixed_index) {
            ptr[VAR_OF(a) + 1u]++;
            ptr[VAR_OF(b) + 1u]++;
        }
    }
    for (uint32_t v = 0; v < n; v++) {
        ptr[v + 1u] += ptr[v];
        cur[v] = ptr[v];
    }
    for (uint32_t i = 0; i < num_edges; i++) {
        uint32_t a = edges[i].from, b = edges[i].to;
        if (a != fixed_index && b != fixed_index) {
            adj[cur[VAR_OF(a)]++] = VAR_OF(b);
            adj[cur[VAR_OF(b)]++] = VAR_OF(a);
        }
    }
    /* Sort each row, drop repeated edges, compact. */
    uint32_t w = 0, start = 0;
    for (uint32_t v = 0; v < n; v++) {
        uint32_t end = ptr[v + 1u];
        sort_u32(adj + start, end - start);
        ptr[v] = w;
        for (uint32_t t = start; t < end; t++) {
            if (t == start || adj[t] != adj[t - 1u]) {
                adj[w++] = adj[t];
            }
        }
        start = end;
    }
    ptr[n] = w;

    rs_status_t st = rs_mindeg_order(&s->order, n, ptr, adj, s->perm, s->iperm);
    RS_VERIFY(st == RS_OK, st);

    /* Strict upper triangle of the permuted matrix by columns, rows ascending. */
    uint32_t *up_ptr = s->up_ptr;
    memset(up_ptr, 0, sizeof(uint32_t) * (n + 1u));
    for (uint32_t a = 0; a < n; a++) {
        for (uint32_t t = ptr[a]; t < ptr[a + 1u]; t++) {
            uint32_t ka = s->iperm[a], kb = s->iperm[adj[t]];
            if (ka < kb) up_ptr[kb + 1u]++;
        }
    }
    for (uint32_t k = 0; k < n; k++) {
        up_ptr[k + 1u] += up_ptr[k];
        cur[k] = up_ptr[k];
    }
    for (uint32_t j = 0; j < n; j++) {
        uint32_t a = s->perm[j];
        for (uint32_t t = ptr[a]; t < ptr[a + 1u]; t++) {
            uint32_t k = s->iperm[adj[t]];
            if (k > j) s->up_row[cur[k]++] = j;
        }
    }

    for (uint32_t p = 0; p < num_poses; p++) {
        if (p == fixed_index) {
            s->kidx[p] = RS_PG_NONE;
        } else {
            s->kidx[p] = s->iperm[VAR_OF(p)];
            s->pose_of[s->kidx[p]] = p;
        }
    }
#undef VAR_OF
    for (uint32_t i = 0; i < num_edges; i++) {
        uint32_t ki = s->kidx[edges[i].from], kj = s->kidx[edges[i].to];
        s->edge_slot[i] = RS_PG_NONE;
        if (ki == RS_PG_NONE || kj == RS_PG_NONE) continue;
        uint32_t r = ki < kj ? ki : kj, c = ki < kj ? kj : ki;
        uint32_t lo = up_ptr[c], hi = up_ptr[c + 1u];
        while (lo < hi) {
            uint32_t mid = lo + (hi - lo) / 2u;
            if (s->up_row[mid] < r) lo = mid + 1u; else hi = mid;
        }
        RS_ASSERT(lo < up_ptr[c + 1u] && s->up_row[lo] == r);
        s->edge_slot[i] = lo;
    }
    return rs_bchol_analyze(&s->chol, n, up_ptr, s->up_row);
}

/* out += a^T m b for 3x3 row-major blocks. */
static void add_atmb(double *out, const double *a, const double *m, const double *b)
{
    double mb[9];
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++) {
            mb[3 * r + c] = m[3 * r] * b[c] + m[3 * r + 1] * b[3 + c] + m[3 * r + 2] * b[6 + c];
        }
    }
    for (int r = 0; r < 3; r++) {
        for (int c = 0; c < 3; c++) {
            out[3 * r + c] += a[r] * mb[c] + a[3 + r] * mb[3 + c] + a[6 + r] * mb[6 + c];
        }
    }
}

/* Cost at poses and, into diag / up_val / grad, the Gauss-Newton system H = J^T W J,
 * g = J^T W e with the IRLS weights of the robust edges. */
static double linearize(rs_pgsolve_t *s, const rs_pose2_t *poses, uint32_t n,
                        const rs_pg_edge_t *edges, uint32_t num_edges)
{
    memset(s->diag, 0, sizeof(double) * 9u * n);
    memset(s->grad, 0, sizeof(double) * 3u * n);
    memset(s->up_val, 0, sizeof(double) * 9u * s->up_ptr[n]);
    double sum = 0.0;
    for (uint32_t i = 0; i < num_edges; i++) {
        const rs_pg_edge_t *ed = &edges[i];
        double e[3], c, sn, dx, dy, w;
        double q = edge_error(&poses[ed->from], &poses[ed->to], ed, e, &c, &sn, &dx, &dy);
        sum += edge_loss(q, ed->robust, s->cfg.huber_scale, &w);
        const double *I = ed->info;
        const double W[9] = {w * I[0], w * I[1], w * I[2], w * I[1], w * I[3],
                             w * I[4], w * I[2], w * I[4], w * I[5]};
        const double Ji[9] = {-c, -sn, -sn * dx + c * dy, sn, -c, -c * dx - sn * dy, 0.0, 0.0, -1.0};
        const double Jj[9] = {c, sn, 0.0, -sn, c, 0.0, 0.0, 0.0, 1.0};
        double We[3];
        for (int r = 0; r < 3; r++) {
            We[r] = W[3 * r] * e[0] + W[3 * r + 1] * e[1] + W[3 * r + 2] * e[2];
        }
        uint32_t ki = s->kidx[ed->from], kj = s->kidx[ed->to];
        if (ki != RS_PG_NONE) {
            double *g = s->grad + 3u * ki;
            for (int r = 0; r < 3; r++) {
                g[r] += Ji[r] * We[0] + Ji[3 + r] * We[1] + Ji[6 + r] * We[2];
            }
            add_atmb(s->diag + 9u * ki, Ji, W, Ji);
        }
        if (kj != RS_PG_NONE) {
            double *g = s->grad + 3u * kj;
            for (int r = 0; r < 3; r++) {
                g[r] += Jj[r] * We[0] + Jj[3 + r] * We[1] + Jj[6 + r] * We[2];
            }
            add_atmb(s->diag + 9u * kj, Jj, W, Jj);
        }
        if (s->edge_slot[i] != RS_PG_NONE) {
            double *blk = s->up_val + 9u * s->edge_slot[i];
            if (ki < kj) {
                add_atmb(blk, Ji, W, Jj);
            } else {
                add_atmb(blk, Jj, W, Ji);
            }
        }
    }
    return 0.5 * sum;
}

static double max_abs(const double *v, uint32_t count)
{
    double m = 0.0;
    for (uint32_t i = 0; i < count; i++) {
        double a = fabs(v[i]);
        m = a > m ? a : m;
    }
    return m;
}

static double clamp_diagonal(double d)
{
    return d < RS_PG_MIN_DIAGONAL ? RS_PG_MIN_DIAGONAL : (d > RS_PG_MAX_DIAGONAL ? RS_PG_MAX_DIAGONAL : d);
}

rs_status_t rs_pgsolve_solve(rs_pgsolve_t *solver, rs_pose2_t *poses, uint32_t num_poses,
                             const rs_pg_edge_t *edges, uint32_t num_edges, uint32_t fixed_index,
                             rs_pgsolve_report_t *report)
{
    RS_VERIFY(solver != NULL && poses != NULL && (edges != NULL || num_edges == 0),
              RS_ERR_INVALID_ARG);
    RS_VERIFY(num_poses > 0 && fixed_index < num_poses, RS_ERR_INVALID_ARG);
    rs_pgsolve_t *s = solver;
    const rs_pgsolve_config_t *cfg = &s->cfg;
    RS_VERIFY(num_poses <= cfg->max_poses && num_edges <= cfg->max_edges, RS_ERR_CAPACITY);
    rs_status_t st;
    for (uint32_t i = 0; i < num_edges; i++) {
        st = rs_pgsolve_check_edge(&edges[i], num_poses);
        RS_VERIFY(st == RS_OK, st);
    }
    st = analyze(s, num_poses, edges, num_edges, fixed_index);
    RS_VERIFY(st == RS_OK, st);

    const uint32_t n = num_poses - 1u;
    memcpy(s->backup, poses, sizeof(rs_pose2_t) * num_poses);
    memcpy(s->trial, poses, sizeof(rs_pose2_t) * num_poses);
    double cost = linearize(s, poses, n, edges, num_edges);
    rs_pgsolve_report_t rep = {cost, cost, 0, 0, 0, s->chol.fill};
    if (!isfinite(cost) || !isfinite(max_abs(s->grad, 3u * n))) {
        if (report) *report = rep;
        return RS_ERR_DIVERGED;
    }
    double radius = RS_PG_INITIAL_RADIUS, decrease_factor = 2.0;
    uint32_t converged = max_abs(s->grad, 3u * n) <= cfg->gradient_tolerance;
    while (!converged && rep.iterations < cfg->max_iterations) {
        rep.iterations++;
        for (uint32_t k = 0; k < n; k++) {
            double *dk = s->damped + 9u * k;
            memcpy(dk, s->diag + 9u * k, 9u * sizeof(double));
            for (int r = 0; r < 3; r++) {
                dk[4 * r] += clamp_diagonal(s->diag[9u * k + 4u * (uint32_t)r]) / radius;
            }
        }
        if (rs_bchol_factor(&s->chol, s->up_ptr, s->up_row, s->up_val, s->damped) != RS_OK) {
            radius /= decrease_factor;
            decrease_factor *= 2.0;
            if (radius < RS_PG_MIN_RADIUS) converged = 1;
            continue;
        }
        for (uint32_t t = 0; t < 3u * n; t++) {
            s->step[t] = -s->grad[t];
        }
        rs_bchol_solve(&s->chol, s->step);

        /* Model decrease from the solved system (H + D/radius) step = -g:
         * -(g.step + step.H.step / 2) = (-g.step + step.D.step / radius) / 2. */
        double g_dot = 0.0, d_dot = 0.0, step_sq = 0.0, x_sq = 0.0;
        for (uint32_t k = 0; k < n; k++) {
            const rs_pose2_t *pk = &poses[s->pose_of[k]];
            rs_pose2_t *tk = &s->trial[s->pose_of[k]];
            const double *dk = s->step + 3u * k;
            for (int r = 0; r < 3; r++) {
                g_dot += s->grad[3u * k + (uint32_t)r] * dk[r];
                d_dot += clamp_diagonal(s->diag[9u * k + 4u * (uint32_t)r]) * dk[r] * dk[r];
                step_sq += dk[r] * dk[r];
            }
            x_sq += pk->x_m * pk->x_m + pk->y_m * pk->y_m + pk->yaw_rad * pk->yaw_rad;
            tk->x_m = pk->x_m + dk[0];
            tk->y_m = pk->y_m + dk[1];
            tk->yaw_rad = wrap_angle(pk->yaw_rad + dk[2]);
        }
        double new_cost = rs_pgsolve_cost(s->trial, edges, num_edges, cfg->huber_scale);
        if (!isfinite(new_cost)) {
            memcpy(poses, s->backup, sizeof(rs_pose2_t) * num_poses);
            rep.final_cost = rs_pgsolve_cost(poses, edges, num_edges, cfg->huber_scale);
            if (report) *report = rep;
            return RS_ERR_DIVERGED;
        }
        double model_decrease = 0.5 * (-g_dot + d_dot / radius);
        double step_norm = sqrt(step_sq), x_norm = sqrt(x_sq);
        int stop = step_norm <= cfg->parameter_tolerance * (x_norm + cfg->parameter_tolerance) ||
                   fabs(cost - new_cost) <= cfg->function_tolerance * cost;
        double quality = model_decrease > 0.0 ? (cost - new_cost) / model_decrease : -1.0;
        if (quality > RS_PG_MIN_RELATIVE_DECREASE || (stop && new_cost < cost)) {
            memcpy(poses, s->trial, sizeof(rs_pose2_t) * num_poses);
            rep.successful_steps++;
            double t = 2.0 * quality - 1.0;
            double shrink = 1.0 - t * t * t;
            radius /= shrink > 1.0 / 3.0 ? shrink : 1.0 / 3.0;
            radius = radius < RS_PG_MAX_RADIUS ? radius : RS_PG_MAX_RADIUS;
            decrease_factor = 2.0;
            cost = linearize(s, poses, n, edges, num_edges);
            if (max_abs(s->grad, 3u * n) <= cfg->gradient_tolerance) stop = 1;
        } else {
            memcpy(s->trial, poses, sizeof(rs_pose2_t) * num_poses);
            radius /= decrease_factor;
            decrease_factor *= 2.0;
            if (radius < RS_PG_MIN_RADIUS) stop = 1;
        }
        converged = (uint32_t)stop;
    }
    rep.final_cost = cost;
    rep.converged = converged;
    if (report) *report = rep;
    return RS_OK;
}
