/*
 * rangeslam — CRC-32 (IEEE 802.3 / zlib: poly 0xEDB88320 reflected, init and xorout 0xFFFFFFFF,
 * check value of "123456789" = 0xCBF43926). Used by the profile format, the profile store and
 * the profile link. A 16-entry nibble table: 64 bytes of flash, two lookups per byte.
 */
#ifndef RANGESLAM_RS_CRC32_H
#define RANGESLAM_RS_CRC32_H

#include "rs_types.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Continues a CRC over `len` bytes of `data` (BORROWS data for the call). Start with crc = 0;
 * the result of one call can be fed to the next, so crc(a+b) = rs_crc32(rs_crc32(0, a), b).
 * data may be NULL when len is 0. O(len), never fails, callable from interrupts. */
uint32_t rs_crc32(uint32_t crc, const void *data, size_t len);

#ifdef __cplusplus
}
#endif

#endif /* RANGESLAM_RS_CRC32_H */
