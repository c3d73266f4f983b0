/*
 * rshost — reading and writing 2D pose graphs (g2o and TORO text formats) for rs_pgo and ceres_pgsolve.
 *
 * Host code (uses the heap and stdio). One record per line, fields separated by blanks:
 *   g2o:  VERTEX_SE2 id x y theta
 *         EDGE_SE2 i j dx dy dtheta I11 I12 I13 I22 I23 I33
 *         FIX id                       (holds that vertex constant; at most one)
 *   TORO: VERTEX2 id x y theta
 *         EDGE2 i j dx dy dtheta I11 I12 I22 I33 I13 I23   (note the different order)
 *         EQUIV i j                    (counted in skipped_lines and otherwise ignored)
 * Blank lines and lines starting with '#' are skipped. Both families may appear in one file
 * unless a format is forced. Anything else is an error that names the line: an unknown tag, a
 * wrong number of fields, a number that does not parse or is not finite, a duplicate vertex id,
 * an edge naming an unknown vertex or the same vertex twice, an information matrix that is not
 * positive semi-definite (rs_pgsolve_check_edge).
 * Poses are stored in ascending vertex id; edges refer to pose indices, in file order.
 */
#ifndef RSHOST_POSEGRAPH_IO_H
#define RSHOST_POSEGRAPH_IO_H

#include <stddef.h>

#include "rangeslam/rs_pgsolve.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum rs_posegraph_format {
    RS_POSEGRAPH_AUTO = 0, /* accept both families of tags */
    RS_POSEGRAPH_G2O = 1,
    RS_POSEGRAPH_TORO = 2
} rs_posegraph_format_t;

typedef struct rs_posegraph {
    rs_pose2_t *poses;      /* owned: num_poses initial guesses, ascending vertex id */
    uint32_t *vertex_ids;   /* owned: the file's id of each pose */
    uint32_t num_poses;
    rs_pg_edge_t *edges;    /* owned: from/to are indices into poses; robust = 0 */
    uint32_t num_edges;
    uint32_t fixed_index;   /* pose held constant: FIX's vertex, else 0 (the lowest id) */
    uint32_t skipped_lines; /* EQUIV records, which no solver here uses */
    uint32_t num_g2o_records;
    uint32_t num_toro_records;
} rs_posegraph_t;

/* Parses text[0..len) (need not be NUL-terminated). FILLS *out (free with rs_posegraph_free;
 * on error *out is left empty). On failure writes "line N: reason" to err (when err_len > 0)
 * and returns RS_ERR_PARSE (bad content, including a file without vertices), or
 * RS_ERR_NO_MEMORY. O(len + E log V). */
rs_status_t rs_posegraph_parse(const char *text, size_t len, rs_posegraph_format_t format,
                               rs_posegraph_t *out, char *err, size_t err_len);

/* Reads and parses a file; errors are prefixed with the path ("path:N: reason"). RS_ERR_IO when
 * the file cannot be read. */
rs_status_t rs_posegraph_read(const char *path, rs_posegraph_format_t format, rs_posegraph_t *out,
                              char *err, size_t err_len);

/* Releases what a parse/read FILLED; leaves *g empty. NULL-safe. */
void rs_posegraph_free(rs_posegraph_t *g);

/* Which edges get the Huber loss: none, the non-odometry ones (vertex ids not consecutive, the
 * loop closures of a SLAM graph) or all. */
typedef enum rs_posegraph_robust {
    RS_POSEGRAPH_ROBUST_NONE = 0,
    RS_POSEGRAPH_ROBUST_LOOPS = 1,
    RS_POSEGRAPH_ROBUST_ALL = 2
} rs_posegraph_robust_t;

/* Sets edges[].robust by the rule; returns the number of robust edges. */
uint32_t rs_posegraph_mark_robust(rs_posegraph_t *g, rs_posegraph_robust_t which);

/* Writes g2o text: VERTEX_SE2 (file ids, poses given, or g->poses when poses is NULL), FIX when
 * the fixed pose is not the first, EDGE_SE2. %.17g, so a re-read gives the same doubles.
 * RS_ERR_IO with a message in err on failure. */
rs_status_t rs_posegraph_write_g2o(const char *path, const rs_posegraph_t *g,
                                   const rs_pose2_t *poses, char *err, size_t err_len);

/* "g2o", "toro" or "auto" to a format; RS_ERR_NOT_FOUND otherwise. */
rs_status_t rs_posegraph_format_from_name(const char *name, rs_posegraph_format_t *format);

#ifdef __cplusplus
}
#endif

#endif
