#include "internal/block_chol.h"

#include <math.h>
#include <string.h>

#define RS_BC_NONE UINT32_MAX

rs_status_t rs_bchol_reserve(rs_bchol_t *c, rs_arena_t *arena, uint32_t max_n, uint32_t max_fill)
{
    memset(c, 0, sizeof(*c));
    c->max_n = max_n;
    c->max_fill = max_fill;
    size_t nn = max_n > 0 ? max_n : 1u;
    size_t nf = max_fill > 0 ? max_fill : 1u;
    c->parent = RS_ARENA_NEW(arena, uint32_t, nn);
    c->col_ptr = RS_ARENA_NEW(arena, uint32_t, nn + 1u);
    c->row_ind = RS_ARENA_NEW(arena, uint32_t, nf);
    c->count = RS_ARENA_NEW(arena, uint32_t, nn);
    c->flag = RS_ARENA_NEW(arena, uint32_t, nn);
    c->path = RS_ARENA_NEW(arena, uint32_t, nn);
    c->stack = RS_ARENA_NEW(arena, uint32_t, nn);
    c->lx = RS_ARENA_NEW(arena, double, 9u * nf);
    c->ld = RS_ARENA_NEW(arena, double, 9u * nn);
    c->work = RS_ARENA_NEW(arena, double, 9u * nn);
    RS_VERIFY(c->parent && c->col_ptr && c->row_ind && c->count && c->flag && c->path && c->stack &&
                  c->lx && c->ld && c->work,
              RS_ERR_NO_MEMORY);
    return RS_OK;
}

/* Pattern of row k of L (columns j < k), as the reach of A(:, k) in the elimination tree.
 * Leaves it in stack[top .. n) in topological order (every node before its ancestors). */
static uint32_t ereach(rs_bchol_t *c, uint32_t k, const uint32_t *ptr, const uint32_t *row)
{
    uint32_t top = c->n;
    c->flag[k] = k;
    for (uint32_t t = ptr[k]; t < ptr[k + 1]; t++) {
        uint32_t i = row[t];
        uint32_t len = 0;
        while (c->flag[i] != k) {
            RS_ASSERT(i < k);
            c->path[len++] = i;
            c->flag[i] = k;
            i = c->parent[i];
        }
        while (len > 0) {
            c->stack[--top] = c->path[--len];
        }
    }
    return top;
}

rs_status_t rs_bchol_analyze(rs_bchol_t *c, uint32_t n, const uint32_t *upper_ptr,
                             const uint32_t *upper_row)
{
    c->n = 0;
    c->fill = 0;
    RS_VERIFY(n <= c->max_n, RS_ERR_CAPACITY);
    /* Elimination tree (Liu), with path compression through `stack` as the ancestor array. */
    uint32_t *ancestor = c->stack;
    for (uint32_t k = 0; k < n; k++) {
        c->parent[k] = RS_BC_NONE;
        ancestor[k] = RS_BC_NONE;
        for (uint32_t t = upper_ptr[k]; t < upper_ptr[k + 1]; t++) {
            uint32_t i = upper_row[t];
            while (i != RS_BC_NONE && i < k) {
                uint32_t inext = ancestor[i];
                ancestor[i] = k;
                if (inext == RS_BC_NONE) {
                    c->parent[i] = k;
                }
                i = inext;
            }
        }
    }
    c->n = n;
    for (uint32_t k = 0; k < n; k++) {
        c->flag[k] = RS_BC_NONE;
        c->count[k] = 0;
    }
    uint64_t total = 0;
    for (uint32_t k = 0; k < n; k++) {
        uint32_t top = ereach(c, k, upper_ptr, upper_row);
        total += n - top;
        for (uint32_t p = top; p < n; p++) {
            c->count[c->stack[p]]++;
        }
    }
    if (total > c->max_fill) {
        c->n = 0;
        return RS_ERR_CAPACITY;
    }
    uint32_t acc = 0, max_col = 0;
    for (uint32_t j = 0; j < n; j++) {
        c->col_ptr[j] = acc;
        acc += c->count[j];
        max_col = c->count[j] > max_col ? c->count[j] : max_col;
        c->count[j] = 0;
        c->flag[j] = RS_BC_NONE;
    }
    c->col_ptr[n] = acc;
    for (uint32_t k = 0; k < n; k++) {
        uint32_t top = ereach(c, k, upper_ptr, upper_row);
        for (uint32_t p = top; p < n; p++) {
            uint32_t j = c->stack[p];
            c->row_ind[c->col_ptr[j] + c->count[j]++] = k;
        }
    }
    c->fill = acc;
    c->max_col = max_col;
    return RS_OK;
}

/* Lower-triangular L of a symmetric 3x3 a; 0 when a is not positive definite. */
static int chol3(const double *a, double *l)
{
    double l00 = a[0];
    if (!(l00 > 0.0)) return 0;
    l00 = sqrt(l00);
    double l10 = a[3] / l00, l20 = a[6] / l00;
    double p1 = a[4] - l10 * l10;
    if (!(p1 > 0.0)) return 0;
    double l11 = sqrt(p1);
    double l21 = (a[7] - l20 * l10) / l11;
    double p2 = a[8] - l20 * l20 - l21 * l21;
    if (!(p2 > 0.0)) return 0;
    double l22 = sqrt(p2);
    l[0] = l00; l[1] = 0.0; l[2] = 0.0;
    l[3] = l10; l[4] = l11; l[5] = 0.0;
    l[6] = l20; l[7] = l21; l[8] = l22;
    return 1;
}

/* y = l^-1 b for the three columns of b (l lower triangular). */
static void lsolve3(const double *l, const double *b, double *y)
{
    for (int col = 0; col < 3; col++) {
        double y0 = b[col] / l[0];
        double y1 = (b[3 + col] - l[3] * y0) / l[4];
        double y2 = (b[6 + col] - l[6] * y0 - l[7] * y1) / l[8];
        y[col] = y0;
        y[3 + col] = y1;
        y[6 + col] = y2;
    }
}

rs_status_t rs_bchol_factor(rs_bchol_t *c, const uint32_t *upper_ptr, const uint32_t *upper_row,
                            const double *upper_val, const double *diag)
{
    uint32_t n = c->n;
    for (uint32_t k = 0; k < n; k++) {
        c->flag[k] = RS_BC_NONE;
        c->count[k] = 0;
    }
    for (uint32_t k = 0; k < n; k++) {
        for (uint32_t t = upper_ptr[k]; t < upper_ptr[k + 1]; t++) {
            memcpy(c->work + 9u * upper_row[t], upper_val + 9u * t, 9u * sizeof(double));
        }
        double d[9];
        memcpy(d, diag + 9u * k, sizeof(d));
        uint32_t top = ereach(c, k, upper_ptr, upper_row);
        for (uint32_t p = top; p < n; p++) {
            uint32_t j = c->stack[p];
            double y[9]; /* L(k, j)^T */
            double *wj = c->work + 9u * j;
            lsolve3(c->ld + 9u * j, wj, y);
            memset(wj, 0, 9u * sizeof(double));
            uint32_t q0 = c->col_ptr[j], q1 = q0 + c->count[j];
            /* The hot loop: W_i -= L(i, j) Y, with Y held in registers. */
            const double y0 = y[0], y1 = y[1], y2 = y[2], y3 = y[3], y4 = y[4], y5 = y[5],
                         y6 = y[6], y7 = y[7], y8 = y[8];
            for (uint32_t q = q0; q < q1; q++) {
                const double *l = c->lx + 9u * q;
                double *wi = c->work + 9u * c->row_ind[q];
                for (int r = 0; r < 3; r++) {
                    const double a = l[3 * r], b = l[3 * r + 1], d2 = l[3 * r + 2];
                    wi[3 * r] -= a * y0 + b * y3 + d2 * y6;
                    wi[3 * r + 1] -= a * y1 + b * y4 + d2 * y7;
                    wi[3 * r + 2] -= a * y2 + b * y5 + d2 * y8;
                }
            }
            for (int r = 0; r < 3; r++) {
                for (int s = 0; s < 3; s++) {
                    d[3 * r + s] -= y[r] * y[s] + y[3 + r] * y[3 + s] + y[6 + r] * y[6 + s];
                }
            }
            RS_ASSERT(c->row_ind[q1] == k);
            double *lkj = c->lx + 9u * q1;
            for (int r = 0; r < 3; r++) {
                for (int s = 0; s < 3; s++) {
                    lkj[3 * r + s] = y[3 * s + r];
                }
            }
            c->count[j]++;
        }
        if (!chol3(d, c->ld + 9u * k)) {
            return RS_ERR_DIVERGED;
        }
    }
    return RS_OK;
}

void rs_bchol_solve(const rs_bchol_t *c, double *b)
{
    uint32_t n = c->n;
    for (uint32_t j = 0; j < n; j++) {
        const double *l = c->ld + 9u * j;
        double *bj = b + 3u * j;
        double y0 = bj[0] / l[0];
        double y1 = (bj[1] - l[3] * y0) / l[4];
        double y2 = (bj[2] - l[6] * y0 - l[7] * y1) / l[8];
        bj[0] = y0;
        bj[1] = y1;
        bj[2] = y2;
        for (uint32_t q = c->col_ptr[j]; q < c->col_ptr[j + 1]; q++) {
            const double *lij = c->lx + 9u * q;
            double *bi = b + 3u * c->row_ind[q];
            bi[0] -= lij[0] * y0 + lij[1] * y1 + lij[2] * y2;
            bi[1] -= lij[3] * y0 + lij[4] * y1 + lij[5] * y2;
            bi[2] -= lij[6] * y0 + lij[7] * y1 + lij[8] * y2;
        }
    }
    for (uint32_t j = n; j-- > 0;) {
        double *bj = b + 3u * j;
        double x0 = bj[0], x1 = bj[1], x2 = bj[2];
        for (uint32_t q = c->col_ptr[j]; q < c->col_ptr[j + 1]; q++) {
            const double *lij = c->lx + 9u * q;
            const double *bi = b + 3u * c->row_ind[q];
            x0 -= lij[0] * bi[0] + lij[3] * bi[1] + lij[6] * bi[2];
            x1 -= lij[1] * bi[0] + lij[4] * bi[1] + lij[7] * bi[2];
            x2 -= lij[2] * bi[0] + lij[5] * bi[1] + lij[8] * bi[2];
        }
        const double *l = c->ld + 9u * j;
        double z2 = x2 / l[8];
        double z1 = (x1 - l[7] * z2) / l[4];
        double z0 = (x0 - l[3] * z1 - l[6] * z2) / l[0];
        bj[0] = z0;
        bj[1] = z1;
        bj[2] = z2;
    }
}
