/*
 * Minimum-degree fill-reducing ordering of a symmetric graph, in memory reserved once.
 *
 * Quotient-graph elimination (George & Liu): an eliminated node becomes an "element" holding the
 * clique of its neighbours, so storage never exceeds the input graph plus one list of n entries.
 * Degrees are exact external degrees; ties go to the most recently updated node of the lowest
 * degree (deterministic). No supervariables or aggressive absorption: the graphs here have a few
 * thousand nodes and the factorisation, not the ordering, dominates a solve.
 */
#ifndef RS_INTERNAL_MINDEG_H
#define RS_INTERNAL_MINDEG_H

#include "internal/arena.h"

typedef struct rs_mindeg {
    uint32_t max_nodes;
    uint32_t max_adj;   /* adjacency entries (2 x undirected edges) */
    uint32_t *vstore;   /* max_adj: per-variable lists, elements first then variables */
    uint32_t *epool;    /* max_adj: element lists */
    uint32_t *vpos, *vcap, *vne, *vnv; /* per node: its list in vstore */
    uint32_t *epos, *elen;             /* per node, once it is an element: its list in epool */
    uint32_t *deg, *head, *next, *prev;
    uint32_t *mark;
    uint32_t *tmp_a, *tmp_b; /* max_nodes each */
    uint8_t *state;          /* 0 variable, 1 element, 2 absorbed element */
} rs_mindeg_t;

/* Reserves the workspace for graphs of up to max_nodes nodes and max_adj adjacency entries.
 * RS_ERR_NO_MEMORY when the arena is short. */
rs_status_t rs_mindeg_reserve(rs_mindeg_t *md, rs_arena_t *arena, uint32_t max_nodes,
                              uint32_t max_adj);

/* Orders the graph given as symmetric CSR (adj[adj_ptr[v] .. adj_ptr[v+1]) are v's neighbours,
 * no self loops, no duplicates). FILLS perm (perm[k] = node eliminated k-th) and iperm (its
 * inverse). RS_ERR_CAPACITY when n or adj_ptr[n] exceed the reservation. */
rs_status_t rs_mindeg_order(rs_mindeg_t *md, uint32_t n, const uint32_t *adj_ptr,
                            const uint32_t *adj, uint32_t *perm, uint32_t *iperm);

#endif
