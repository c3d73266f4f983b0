/*
 * Sparse Cholesky factorisation H = L L^T of a symmetric positive definite matrix made of 3x3
 * blocks, in memory reserved once. Up-looking (row by row, as CSparse's cs_chol) over the
 * elimination tree: the symbolic step finds the pattern of L once, the numeric step can then run
 * any number of times on new values with the same pattern.
 *
 * Input pattern: the strict upper triangle by columns (block rows j < k of block column k,
 * ascending), upper_ptr[n + 1] / upper_row[nnz]. Values: upper_val[9 * t] is the row-major block
 * H(upper_row[t], k) of entry t; diag[9 * k] the block H(k, k). Blocks are row-major 3x3.
 */
#ifndef RS_INTERNAL_BLOCK_CHOL_H
#define RS_INTERNAL_BLOCK_CHOL_H

#include "internal/arena.h"

typedef struct rs_bchol {
    uint32_t max_n;
    uint32_t max_fill;
    uint32_t n;          /* set by analyze */
    uint32_t fill;       /* off-diagonal blocks of L, set by analyze */
    uint32_t max_col;    /* largest column of L (blocks below the diagonal) */
    uint32_t *parent;    /* elimination tree, UINT32_MAX for roots */
    uint32_t *col_ptr;   /* n + 1: column j of L is rows row_ind[col_ptr[j] .. col_ptr[j+1]) */
    uint32_t *row_ind;   /* max_fill */
    uint32_t *count;     /* n: work, then entries filled per column */
    uint32_t *flag;      /* n */
    uint32_t *path;      /* n */
    uint32_t *stack;     /* n */
    double *lx;          /* 9 x max_fill: L(row_ind[t], j), row-major */
    double *ld;          /* 9 x max_n: diagonal blocks L(k, k), lower triangular */
    double *work;        /* 9 x max_n, zero between calls */
} rs_bchol_t;

/* Reserves for up to max_n block columns and max_fill off-diagonal blocks of L. */
rs_status_t rs_bchol_reserve(rs_bchol_t *c, rs_arena_t *arena, uint32_t max_n, uint32_t max_fill);

/* Symbolic factorisation. RS_ERR_CAPACITY when n > max_n or L needs more than max_fill blocks.
 * O(n + nnz(L)). */
rs_status_t rs_bchol_analyze(rs_bchol_t *c, uint32_t n, const uint32_t *upper_ptr,
                             const uint32_t *upper_row);

/* Numeric factorisation with the pattern of the last analyze. RS_ERR_DIVERGED when H is not
 * (numerically) positive definite. O(27 x sum over columns of (column length)^2). */
rs_status_t rs_bchol_factor(rs_bchol_t *c, const uint32_t *upper_ptr, const uint32_t *upper_row,
                            const double *upper_val, const double *diag);

/* Solves L L^T x = b in place (b has 3 n entries). O(nnz(L)). */
void rs_bchol_solve(const rs_bchol_t *c, double *b);

#endif
