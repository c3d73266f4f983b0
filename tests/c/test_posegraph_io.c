/* g2o / TORO pose-graph reader: field orders, ids, records it skips, errors with line numbers,
 * and a write -> read round trip that keeps every double. */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "rshost/posegraph_io.h"

static rs_status_t parse(const char *text, rs_posegraph_format_t fmt, rs_posegraph_t *g, char *err,
                         size_t err_len)
{
    return rs_posegraph_parse(text, strlen(text), fmt, g, err, err_len);
}

static void test_g2o_fields_and_info_order(void **state)
{
    (void)state;
    const char *text =
        "# a comment\n"
        "VERTEX_SE2 10 0 0 0\n"
        "\n"
        "VERTEX_SE2 11 1.5 -2 0.25\r\n"
        "EDGE_SE2 10 11 1.5 -2 0.25 1 2 3 40 5 600\n";
    rs_posegraph_t g;
    char err[128];
    assert_int_equal(parse(text, RS_POSEGRAPH_AUTO, &g, err, sizeof(err)), RS_OK);
    assert_int_equal(g.num_poses, 2);
    assert_int_equal(g.num_edges, 1);
    assert_int_equal(g.vertex_ids[1], 11);
    assert_true(g.poses[1].x_m == 1.5 && g.poses[1].y_m == -2.0 && g.poses[1].yaw_rad == 0.25);
    const rs_pg_edge_t *e = &g.edges[0];
    assert_int_equal(e->from, 0);
    assert_int_equal(e->to, 1);
    /* g2o: I11 I12 I13 I22 I23 I33 -> xx xy xt yy yt tt */
    const double want[6] = {1, 2, 3, 40, 5, 600};
    assert_memory_equal(e->info, want, sizeof(want));
    assert_int_equal(g.fixed_index, 0);
    assert_int_equal(g.num_g2o_records, 3);
    rs_posegraph_free(&g);
    assert_null(g.poses);
}

static void test_toro_info_order_equiv_and_id_sorting(void **state)
{
    (void)state;
    /* Vertices out of order; TORO: I11 I12 I22 I33 I13 I23. */
    const char *text =
        "VERTEX2 2 2 0 0\n"
        "VERTEX2 0 0 0 0\n"
        "VERTEX2 1 1 0 0\n"
        "EDGE2 0 1 1 0 0 10 1 20 30 2 3\n"
        "EDGE2 2 1 -1 0 0 1 0 1 1 0 0\n"
        "EQUIV 2 0\n";
    rs_posegraph_t g;
    assert_int_equal(parse(text, RS_POSEGRAPH_TORO, &g, NULL, 0), RS_OK);
    assert_int_equal(g.num_poses, 3);
    for (uint32_t i = 0; i < 3; i++) {
        assert_int_equal(g.vertex_ids[i], i);
        assert_true(g.poses[i].x_m == (double)i);
    }
    const double want[6] = {10, 1, 2, 20, 3, 30};
    assert_memory_equal(g.edges[0].info, want, sizeof(want));
    assert_int_equal(g.edges[1].from, 2);
    assert_int_equal(g.edges[1].to, 1);
    assert_int_equal(g.skipped_lines, 1);
    assert_int_equal(rs_posegraph_mark_robust(&g, RS_POSEGRAPH_ROBUST_LOOPS), 0);
    assert_int_equal(rs_posegraph_mark_robust(&g, RS_POSEGRAPH_ROBUST_ALL), 2);
    rs_posegraph_free(&g);
}

static void test_fix_record_sets_fixed_pose_and_loops_are_robust(void **state)
{
    (void)state;
    const char *text =
        "VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 1 0 0\nVERTEX_SE2 2 2 0 0\nFIX 1\n"
        "EDGE_SE2 0 1 1 0 0 1 0 0 1 0 1\nEDGE_SE2 0 2 2 0 0 1 0 0 1 0 1\n";
    rs_posegraph_t g;
    assert_int_equal(parse(text, RS_POSEGRAPH_G2O, &g, NULL, 0), RS_OK);
    assert_int_equal(g.fixed_index, 1);
    assert_int_equal(rs_posegraph_mark_robust(&g, RS_POSEGRAPH_ROBUST_LOOPS), 1);
    assert_int_equal(g.edges[0].robust, 0);
    assert_int_equal(g.edges[1].robust, 1);
    rs_posegraph_free(&g);
}

typedef struct bad_case {
    const char *text;
    rs_posegraph_format_t format;
    const char *expect; /* substring of the message */
} bad_case_t;

static void test_malformed_input_names_the_line(void **state)
{
    (void)state;
    static const bad_case_t cases[] = {
        {"VERTEX_SE2 0 0 0 0\nVERTEX_SE2 1 0 0\n", RS_POSEGRAPH_AUTO, "line 2: VERTEX_SE2 needs 4 fields"},
        {"VERTEX2 0 0 0 0\nEDGE2 0 1 1 0 0 1 0 1 1 0 0 7\n", RS_POSEGRAPH_AUTO, "line 2: EDGE2 needs 11"},
        {"VERTEX2 0 0 0 0\n\nVERTEX2 1 nan 0 0\n", RS_POSEGRAPH_AUTO, "line 3: VERTEX2: field 2 'nan'"},
        {"VERTEX2 0 0 0 0\nVERTEX2 1 1e999 0 0\n", RS_POSEGRAPH_AUTO, "line 2:"},
        {"VERTEX2 0 0 0 0\nVERTEX2 -1 0 0 0\n", RS_POSEGRAPH_AUTO, "line 2: VERTEX2: vertex id '-1'"},
        {"VERTEX2 0 0 0 0\nVERTEX2 1 0 0 0\nVERTEX2 0 5 0 0\n", RS_POSEGRAPH_AUTO,
         "line 3: vertex 0 already defined on line 1"},
        {"VERTEX2 0 0 0 0\nVERTEX2 1 0 0 0\nEDGE2 0 7 1 0 0 1 0 1 1 0 0\n", RS_POSEGRAPH_AUTO,
         "line 3: edge names vertex 7"},
        {"VERTEX2 0 0 0 0\nEDGE2 0 0 1 0 0 1 0 1 1 0 0\n", RS_POSEGRAPH_AUTO, "line 2: EDGE2 connects vertex 0"},
        {"VERTEX2 0 0 0 0\nVERTEX2 1 0 0 0\nEDGE2 0 1 1 0 0 1 5 1 1 0 0\n", RS_POSEGRAPH_AUTO,
         "line 3: information matrix is not positive semi-definite"},
        {"VERTEX2 0 0 0 0\nVERTEX_XY 1 0 0\n", RS_POSEGRAPH_AUTO, "line 2: unknown record 'VERTEX_XY'"},
        {"VERTEX2 0 0 0 0\n", RS_POSEGRAPH_G2O, "line 1: 'VERTEX2' is not a g2o record"},
        {"VERTEX_SE2 0 0 0 0\n", RS_POSEGRAPH_TORO, "line 1: 'VERTEX_SE2' is not a TORO record"},
        {"VERTEX_SE2 0 0 0 0\nFIX 0\nFIX 3\n", RS_POSEGRAPH_AUTO, "line 3: a second fixed vertex"},
        {"VERTEX_SE2 0 0 0 0\nFIX 4\n", RS_POSEGRAPH_AUTO, "line 2: FIX names vertex 4"},
        {"# nothing\n", RS_POSEGRAPH_AUTO, "no vertices"},
    };
    for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        rs_posegraph_t g;
        char err[256] = "";
        rs_status_t st = parse(cases[i].text, cases[i].format, &g, err, sizeof(err));
        if (st != RS_ERR_PARSE || strstr(err, cases[i].expect) == NULL) {
            fail_msg("case %zu: status %d, message '%s', expected '%s'", i, (int)st, err, cases[i].expect);
        }
        assert_null(g.poses);
        assert_int_equal(g.num_poses, 0);
    }
}

static void test_write_then_read_keeps_every_double(void **state)
{
    (void)state;
    const char *text =
        "VERTEX2 3 0.1 0.2 0.3\nVERTEX2 5 1.0000000000000002 -3.3333333333333335 3.141592653589793\n"
        "EDGE2 3 5 0.9 -3.5 2.8 11.1 0.01 22.2 33.3 0.02 0.03\n";
    rs_posegraph_t a, b;
    assert_int_equal(parse(text, RS_POSEGRAPH_AUTO, &a, NULL, 0), RS_OK);
    char path[] = "/tmp/rs_posegraph_io_XXXXXX";
    int fd = mkstemp(path);
    assert_true(fd >= 0);
    close(fd);
    char err[256];
    assert_int_equal(rs_posegraph_write_g2o(path, &a, NULL, err, sizeof(err)), RS_OK);
    assert_int_equal(rs_posegraph_read(path, RS_POSEGRAPH_G2O, &b, err, sizeof(err)), RS_OK);
    assert_int_equal(b.num_poses, 2);
    assert_int_equal(b.num_edges, 1);
    assert_memory_equal(a.poses, b.poses, 2 * sizeof(rs_pose2_t));
    assert_memory_equal(a.vertex_ids, b.vertex_ids, 2 * sizeof(uint32_t));
    assert_memory_equal(a.edges, b.edges, sizeof(rs_pg_edge_t));
    rs_posegraph_free(&b);
    /* A file error carries the path and the line. */
    FILE *fp = fopen(path, "w");
    assert_non_null(fp);
    fputs("VERTEX_SE2 0 0 0 0\nEDGE_SE2 0 1\n", fp);
    fclose(fp);
    assert_int_equal(rs_posegraph_read(path, RS_POSEGRAPH_AUTO, &b, err, sizeof(err)), RS_ERR_PARSE);
    char want[64];
    snprintf(want, sizeof(want), "%s:2: EDGE_SE2 needs 11", path);
    assert_non_null(strstr(err, want));
    unlink(path);
    assert_int_equal(rs_posegraph_read(path, RS_POSEGRAPH_AUTO, &b, err, sizeof(err)), RS_ERR_IO);
    assert_non_null(strstr(err, path));
    rs_posegraph_free(&a);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_g2o_fields_and_info_order),
        cmocka_unit_test(test_toro_info_order_equiv_and_id_sorting),
        cmocka_unit_test(test_fix_record_sets_fixed_pose_and_loops_are_robust),
        cmocka_unit_test(test_malformed_input_names_the_line),
        cmocka_unit_test(test_write_then_read_keeps_every_double),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
