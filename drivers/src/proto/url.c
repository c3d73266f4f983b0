/* Transport URL parsing. OS-free. */
#include <string.h>

#include "rsdrv/rs_transport.h"

static rs_status_t copy_field(char *dst, size_t cap, const char *src, size_t n)
{
    RS_VERIFY(n < cap, RS_ERR_PARSE);
    memcpy(dst, src, n);
    dst[n] = '\0';
    return RS_OK;
}

rs_status_t rs_url_parse(const char *url, rs_url_t *out)
{
    RS_VERIFY(url && out, RS_ERR_INVALID_ARG);
    memset(out, 0, sizeof *out);
    const char *sep = strstr(url, "://");
    RS_VERIFY(sep && sep > url, RS_ERR_PARSE);
    RS_VERIFY(copy_field(out->scheme, sizeof out->scheme, url, (size_t)(sep - url)) == RS_OK, RS_ERR_PARSE);
    const char *p = sep + 3;
    const char *q = strchr(p, '?');
    size_t plen = q ? (size_t)(q - p) : strlen(p);
    RS_VERIFY(copy_field(out->path, sizeof out->path, p, plen) == RS_OK, RS_ERR_PARSE);
    if (!q) {
        return RS_OK;
    }
    q++;
    while (*q) {
        const char *amp = strchr(q, '&');
        size_t n = amp ? (size_t)(amp - q) : strlen(q);
        if (n > 0) {
            RS_VERIFY(out->num_params < RS_URL_MAX_PARAMS, RS_ERR_PARSE);
            const char *eq = memchr(q, '=', n);
            size_t klen = eq ? (size_t)(eq - q) : n;
            RS_VERIFY(klen > 0, RS_ERR_PARSE);
            uint32_t k = out->num_params;
            RS_VERIFY(copy_field(out->params[k].key, sizeof out->params[k].key, q, klen) == RS_OK, RS_ERR_PARSE);
            if (eq) {
                RS_VERIFY(copy_field(out->params[k].value, sizeof out->params[k].value, eq + 1, n - klen - 1) == RS_OK,
                          RS_ERR_PARSE);
            } else {
                out->params[k].value[0] = '1'; /* a bare flag means "on" */
                out->params[k].value[1] = '\0';
            }
            out->num_params++;
        }
        q += n;
        if (*q == '&') {
            q++;
        }
    }
    return RS_OK;
}

const char *rs_url_param(const rs_url_t *url, const char *key)
{
    for (uint32_t i = 0; i < url->num_params; i++) {
        if (strcmp(url->params[i].key, key) == 0) {
            return url->params[i].value;
        }
    }
    return NULL;
}

rs_status_t rs_url_param_u32(const rs_url_t *url, const char *key, uint32_t def, uint32_t *out)
{
    const char *v = rs_url_param(url, key);
    if (!v) {
        *out = def;
        return RS_OK;
    }
    uint32_t base = 10;
    if (v[0] == '0' && (v[1] == 'x' || v[1] == 'X')) {
        base = 16;
        v += 2;
    }
    RS_VERIFY(*v, RS_ERR_PARSE);
    uint64_t acc = 0;
    for (; *v; v++) {
        uint32_t d;
        if (*v >= '0' && *v <= '9') {
            d = (uint32_t)(*v - '0');
        } else if (base == 16 && *v >= 'a' && *v <= 'f') {
            d = (uint32_t)(*v - 'a' + 10);
        } else if (base == 16 && *v >= 'A' && *v <= 'F') {
            d = (uint32_t)(*v - 'A' + 10);
        } else {
            return RS_ERR_PARSE;
        }
        RS_VERIFY(d < base, RS_ERR_PARSE);
        acc = acc * base + d;
        RS_VERIFY(acc <= 0xFFFFFFFFu, RS_ERR_PARSE);
    }
    *out = (uint32_t)acc;
    return RS_OK;
}
