#include "internal/mindeg.h"

#include <string.h>

#define RS_MD_NONE UINT32_MAX

rs_status_t rs_mindeg_reserve(rs_mindeg_t *md, rs_arena_t *arena, uint32_t max_nodes,
                              uint32_t max_adj)
{
    memset(md, 0, sizeof(*md));
    md->max_nodes = max_nodes;
    md->max_adj = max_adj;
    size_t na = max_adj > 0 ? max_adj : 1u;
    size_t nn = max_nodes > 0 ? max_nodes : 1u;
    md->vstore = RS_ARENA_NEW(arena, uint32_t, na);
    md->epool = RS_ARENA_NEW(arena, uint32_t, na);
    uint32_t **per_node[] = {&md->vpos, &md->vcap, &md->vne, &md->vnv, &md->epos, &md->elen,
                             &md->deg, &md->head, &md->next, &md->prev, &md->mark,
                             &md->tmp_a, &md->tmp_b};
    for (size_t i = 0; i < sizeof(per_node) / sizeof(per_node[0]); i++) {
        *per_node[i] = RS_ARENA_NEW(arena, uint32_t, nn);
        RS_VERIFY(*per_node[i] != NULL, RS_ERR_NO_MEMORY);
    }
    md->state = RS_ARENA_NEW(arena, uint8_t, nn);
    RS_VERIFY(md->vstore != NULL && md->epool != NULL && md->state != NULL, RS_ERR_NO_MEMORY);
    return RS_OK;
}

static void bucket_insert(rs_mindeg_t *md, uint32_t v, uint32_t d)
{
    md->deg[v] = d;
    md->prev[v] = RS_MD_NONE;
    md->next[v] = md->head[d];
    if (md->head[d] != RS_MD_NONE) {
        md->prev[md->head[d]] = v;
    }
    md->head[d] = v;
}

static void bucket_remove(rs_mindeg_t *md, uint32_t v)
{
    if (md->prev[v] != RS_MD_NONE) {
        md->next[md->prev[v]] = md->next[v];
    } else {
        md->head[md->deg[v]] = md->next[v];
    }
    if (md->next[v] != RS_MD_NONE) {
        md->prev[md->next[v]] = md->prev[v];
    }
}

/* Fresh marker value; clears the marks on wrap-around so a stale mark never aliases. */
static uint32_t next_stamp(rs_mindeg_t *md, uint32_t *stamp, uint32_t n)
{
    if (*stamp == UINT32_MAX - 1u) {
        memset(md->mark, 0, sizeof(uint32_t) * n);
        *stamp = 0;
    }
    return ++*stamp;
}

/* Compacts the live element lists to the front of the pool (in elimination order, which is
 * also their order in the pool). Returns the entries in use. */
static uint32_t collect_garbage(rs_mindeg_t *md, const uint32_t *perm, uint32_t eliminated)
{
    uint32_t used = 0;
    for (uint32_t i = 0; i < eliminated; i++) {
        uint32_t e = perm[i];
        if (md->state[e] != 1u) {
            continue;
        }
        memmove(md->epool + used, md->epool + md->epos[e], sizeof(uint32_t) * md->elen[e]);
        md->epos[e] = used;
        used += md->elen[e];
    }
    return used;
}

rs_status_t rs_mindeg_order(rs_mindeg_t *md, uint32_t n, const uint32_t *adj_ptr,
                            const uint32_t *adj, uint32_t *perm, uint32_t *iperm)
{
    RS_VERIFY(n <= md->max_nodes, RS_ERR_CAPACITY);
    uint32_t nadj = adj_ptr[n];
    RS_VERIFY(nadj <= md->max_adj, RS_ERR_CAPACITY);
    memcpy(md->vstore, adj, sizeof(uint32_t) * nadj);
    for (uint32_t v = 0; v < n; v++) {
        md->vpos[v] = adj_ptr[v];
        md->vcap[v] = adj_ptr[v + 1] - adj_ptr[v];
        md->vne[v] = 0;
        md->vnv[v] = md->vcap[v];
        md->state[v] = 0;
        md->mark[v] = 0;
        md->head[v] = RS_MD_NONE;
    }
    for (uint32_t v = 0; v < n; v++) {
        bucket_insert(md, v, md->vcap[v]);
    }
    uint32_t used = 0, stamp = 0, mindeg = 0;
    for (uint32_t k = 0; k < n; k++) {
        while (md->head[mindeg] == RS_MD_NONE) {
            mindeg++;
        }
        uint32_t p = md->head[mindeg];
        bucket_remove(md, p);
        perm[k] = p;
        iperm[p] = k;

        /* L_p = (A_p u union of the elements of p) minus p; those elements are absorbed. */
        uint32_t s = next_stamp(md, &stamp, n);
        md->mark[p] = s;
        uint32_t len = 0;
        const uint32_t *lp = md->vstore + md->vpos[p];
        for (uint32_t i = md->vne[p]; i < md->vne[p] + md->vnv[p]; i++) {
            uint32_t w = lp[i];
            if (md->state[w] == 0u && md->mark[w] != s) {
                md->mark[w] = s;
                md->tmp_a[len++] = w;
            }
        }
        for (uint32_t i = 0; i < md->vne[p]; i++) {
            uint32_t e = lp[i];
            if (md->state[e] != 1u) {
                continue;
            }
            const uint32_t *le = md->epool + md->epos[e];
            for (uint32_t t = 0; t < md->elen[e]; t++) {
                uint32_t w = le[t];
                if (md->state[w] == 0u && md->mark[w] != s) {
                    md->mark[w] = s;
                    md->tmp_a[len++] = w;
                }
            }
            md->state[e] = 2u;
        }
        md->state[p] = 1u;
        if (used + len > md->max_adj) {
            used = collect_garbage(md, perm, k);
            /* Live element storage never exceeds the input graph (see the header). */
            RS_VERIFY(used + len <= md->max_adj, RS_ERR_CAPACITY);
        }
        md->epos[p] = used;
        md->elen[p] = len;
        memcpy(md->epool + used, md->tmp_a, sizeof(uint32_t) * len);
        used += len;

        /* Each v in L_p: drop absorbed elements, add p, drop variables now covered by p. Every v
         * loses p or an absorbed element, so the list never outgrows its slot. */
        for (uint32_t a = 0; a < len; a++) {
            uint32_t v = md->tmp_a[a];
            bucket_remove(md, v);
            uint32_t *lv = md->vstore + md->vpos[v];
            uint32_t nb = 0;
            for (uint32_t i = 0; i < md->vne[v]; i++) {
                if (md->state[lv[i]] == 1u) {
                    md->tmp_b[nb++] = lv[i];
                }
            }
            md->tmp_b[nb++] = p;
            uint32_t ne = nb;
            for (uint32_t i = md->vne[v]; i < md->vne[v] + md->vnv[v]; i++) {
                uint32_t w = lv[i];
                if (md->state[w] == 0u && md->mark[w] != s) {
                    md->tmp_b[nb++] = w;
                }
            }
            RS_ASSERT(nb <= md->vcap[v]);
            memcpy(lv, md->tmp_b, sizeof(uint32_t) * nb);
            md->vne[v] = ne;
            md->vnv[v] = nb - ne;
        }

        /* Exact external degrees of the touched variables; element lists lose their eliminated
         * members on the way. */
        for (uint32_t a = 0; a < len; a++) {
            uint32_t v = md->tmp_a[a];
            uint32_t s2 = next_stamp(md, &stamp, n);
            md->mark[v] = s2;
            uint32_t d = 0;
            const uint32_t *lv = md->vstore + md->vpos[v];
            for (uint32_t i = md->vne[v]; i < md->vne[v] + md->vnv[v]; i++) {
                if (md->mark[lv[i]] != s2) {
                    md->mark[lv[i]] = s2;
                    d++;
                }
            }
            for (uint32_t i = 0; i < md->vne[v]; i++) {
                uint32_t e = lv[i];
                uint32_t *le = md->epool + md->epos[e];
                uint32_t keep = 0;
                for (uint32_t t = 0; t < md->elen[e]; t++) {
                    uint32_t w = le[t];
                    if (md->state[w] != 0u) {
                        continue;
                    }
                    le[keep++] = w;
                    if (md->mark[w] != s2) {
                        md->mark[w] = s2;
                        d++;
                    }
                }
                md->elen[e] = keep;
            }
            bucket_insert(md, v, d);
            if (d < mindeg) {
                mindeg = d;
            }
        }
    }
    return RS_OK;
}
