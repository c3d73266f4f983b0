/* A file as the profile store's block device (host boards). Erased bytes are 0xFF, as on flash. */
#include <string.h>
#include <unistd.h>

#include "rsrt/blockdev.h"

static rs_status_t seek_to(rs_blockdev_file_t *bd, uint32_t block, uint32_t off)
{
    long pos = (long)block * (long)bd->dev.block_bytes + (long)off;
    return fseek(bd->fp, pos, SEEK_SET) == 0 ? RS_OK : RS_ERR_IO;
}

static rs_status_t file_read(void *ctx, uint32_t block, uint32_t off, void *buf, uint32_t n)
{
    rs_blockdev_file_t *bd = (rs_blockdev_file_t *)ctx;
    RS_VERIFY(block < bd->dev.block_count && off + (uint64_t)n <= bd->dev.block_bytes, RS_ERR_INVALID_ARG);
    RS_VERIFY(seek_to(bd, block, off) == RS_OK, RS_ERR_IO);
    return fread(buf, 1, n, bd->fp) == n ? RS_OK : RS_ERR_IO;
}

static rs_status_t file_prog(void *ctx, uint32_t block, uint32_t off, const void *buf, uint32_t n)
{
    rs_blockdev_file_t *bd = (rs_blockdev_file_t *)ctx;
    RS_VERIFY(block < bd->dev.block_count && off + (uint64_t)n <= bd->dev.block_bytes, RS_ERR_INVALID_ARG);
    RS_VERIFY(seek_to(bd, block, off) == RS_OK, RS_ERR_IO);
    return fwrite(buf, 1, n, bd->fp) == n ? RS_OK : RS_ERR_IO;
}

static rs_status_t file_erase(void *ctx, uint32_t block)
{
    rs_blockdev_file_t *bd = (rs_blockdev_file_t *)ctx;
    RS_VERIFY(block < bd->dev.block_count, RS_ERR_INVALID_ARG);
    RS_VERIFY(seek_to(bd, block, 0) == RS_OK, RS_ERR_IO);
    uint8_t ff[256];
    memset(ff, 0xFF, sizeof ff);
    for (uint32_t done = 0; done < bd->dev.block_bytes;) {
        uint32_t n = bd->dev.block_bytes - done < sizeof ff ? bd->dev.block_bytes - done : (uint32_t)sizeof ff;
        RS_VERIFY(fwrite(ff, 1, n, bd->fp) == n, RS_ERR_IO);
        done += n;
    }
    return RS_OK;
}

static rs_status_t file_sync(void *ctx)
{
    rs_blockdev_file_t *bd = (rs_blockdev_file_t *)ctx;
    RS_VERIFY(fflush(bd->fp) == 0, RS_ERR_IO);
    return fsync(fileno(bd->fp)) == 0 ? RS_OK : RS_ERR_IO;
}

rs_status_t rs_blockdev_file_open(rs_blockdev_file_t *bd, const char *path, uint32_t block_bytes,
                                  uint32_t block_count)
{
    RS_VERIFY(bd != NULL && path != NULL && block_bytes > 0u && block_count > 0u, RS_ERR_INVALID_ARG);
    memset(bd, 0, sizeof *bd);
    long want = (long)block_bytes * (long)block_count;
    FILE *fp = fopen(path, "r+b");
    if (fp == NULL) {
        fp = fopen(path, "w+b");
        RS_VERIFY(fp != NULL, RS_ERR_IO);
    }
    if (fseek(fp, 0, SEEK_END) != 0) {
        fclose(fp);
        return RS_ERR_IO;
    }
    long have = ftell(fp);
    /* A file of fewer whole blocks (made by an older build) grows by erased blocks. */
    if (have > want || have % (long)block_bytes != 0) {
        fclose(fp);
        return RS_ERR_BAD_INPUT;
    }
    bd->fp = fp;
    bd->dev.context = bd;
    bd->dev.read = file_read;
    bd->dev.prog = file_prog;
    bd->dev.erase = file_erase;
    bd->dev.sync = file_sync;
    bd->dev.block_bytes = block_bytes;
    bd->dev.block_count = block_count;
    bd->dev.prog_bytes = 1;
    if (have < want) {
        for (uint32_t b = (uint32_t)(have / (long)block_bytes); b < block_count; ++b) {
            if (file_erase(bd, b) != RS_OK) {
                rs_blockdev_file_close(bd);
                return RS_ERR_IO;
            }
        }
        if (file_sync(bd) != RS_OK) {
            rs_blockdev_file_close(bd);
            return RS_ERR_IO;
        }
    }
    return RS_OK;
}

void rs_blockdev_file_close(rs_blockdev_file_t *bd)
{
    if (bd != NULL && bd->fp != NULL) {
        fclose(bd->fp);
        bd->fp = NULL;
    }
}
