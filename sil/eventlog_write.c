/* eventlog_write.c - see eventlog_write.h */
#include "eventlog_write.h"

#include <errno.h>
#include <fcntl.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define EVLOG_MAGIC 0xEDA1DA01u

static void put32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)(v >> 24);
    p[1] = (uint8_t)(v >> 16);
    p[2] = (uint8_t)(v >> 8);
    p[3] = (uint8_t)v;
}

static void put64(uint8_t *p, uint64_t v)
{
    put32(p, (uint32_t)(v >> 32));
    put32(p + 4, (uint32_t)v);
}

int evlog_open(evlog_t *l, const char *path, size_t cap)
{
    memset(l, 0, sizeof *l);
    l->fd = -1;
    l->rec = (size_t)-1;
    if (cap < EVLOG_HEADER) {
        errno = EINVAL;
        return -1;
    }
    l->buf = malloc(cap);
    if (!l->buf) {
        return -1;
    }
    memset(l->buf, 0, cap);
    l->cap = cap;
    l->fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    if (l->fd < 0) {
        int e = errno;
        free(l->buf);
        l->buf = NULL;
        errno = e;
        return -1;
    }
    return 0;
}

static uint32_t get32(const uint8_t *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | (uint32_t)p[3];
}

/* The first off bytes of the buffer reached the file, and the rest could
 * not be written.  The file is cut back to the end of the last whole event
 * among those off bytes (the events in the buffer are walked from their
 * headers, from l->skip on), and what follows it stays buffered. */
static void keep_written(evlog_t *l, size_t off)
{
    size_t b = l->skip; /* the last event boundary <= off */
    size_t next = b;    /* the first event boundary >= off */
    if (b > off) {
        b = 0; /* (off is within the tail of an event begun in an earlier flush) */
    } else {
        while (next < off && next + EVLOG_HEADER <= l->len) {
            const uint8_t *h = l->buf + next;
            next += EVLOG_HEADER + (size_t)get32(h + 20) + (size_t)get32(h + 24);
            if (next <= off) {
                b = next;
            }
        }
    }
    size_t keep = b; /* bytes that stay in the file, taken out of the buffer */
    size_t skip = 0;
    if (l->skip > 0 || ftruncate(l->fd, l->written + (off_t)b) != 0 ||
        lseek(l->fd, l->written + (off_t)b, SEEK_SET) != l->written + (off_t)b) {
        /* (not a file that can be cut: /dev/full, a pipe) what was written
         * stays written, the rest stays buffered, nothing is written twice */
        keep = off;
        skip = next > off ? next - off : 0;
    }
    memmove(l->buf, l->buf + keep, l->len - keep);
    l->len -= keep;
    l->written += (off_t)keep;
    l->skip = skip;
    if (l->rec != (size_t)-1) { /* an event begun: it moves with the buffer */
        l->rec -= keep;
        l->data -= keep;
    }
}

int evlog_flush(evlog_t *l)
{
    size_t off = 0;
    while (off < l->len) {
        ssize_t w = write(l->fd, l->buf + off, l->len - off);
        if (w < 0) {
            if (errno == EINTR) {
                continue;
            }
            int e = errno;
            if (off > 0) {
                keep_written(l, off);
            }
            errno = e;
            return -1;
        }
        off += (size_t)w;
    }
    l->written += (off_t)l->len;
    l->len = 0;
    l->skip = 0;
    return 0;
}

uint8_t *evlog_begin(evlog_t *l, const char *prefix, size_t plen, const char *name, size_t nlen,
                     size_t maxdata)
{
    l->rec = (size_t)-1;
    const size_t clen = plen + nlen;
    if (clen > INT32_MAX || maxdata > INT32_MAX || EVLOG_HEADER + clen + maxdata > l->cap) {
        errno = EMSGSIZE;
        return NULL;
    }
    if (l->cap - l->len < EVLOG_HEADER + clen + maxdata && evlog_flush(l) != 0) {
        return NULL;
    }
    uint8_t *p = l->buf + l->len;
    memcpy(p + EVLOG_HEADER, prefix, plen);
    memcpy(p + EVLOG_HEADER + plen, name, nlen);
    put32(p + 20, (uint32_t)clen);
    l->rec = l->len;
    l->data = l->len + EVLOG_HEADER + clen;
    return l->buf + l->data;
}

void evlog_end(evlog_t *l, int64_t timestamp, size_t datalen)
{
    if (l->rec == (size_t)-1) {
        return;
    }
    uint8_t *p = l->buf + l->rec;
    put32(p, EVLOG_MAGIC);
    put64(p + 4, (uint64_t)l->eventnum);
    put64(p + 12, (uint64_t)timestamp);
    put32(p + 24, (uint32_t)datalen);
    l->len = l->data + datalen;
    l->rec = (size_t)-1;
    l->eventnum++;
}

int evlog_close(evlog_t *l)
{
    int rc = 0, e = 0;
    if (l->fd >= 0) {
        if (evlog_flush(l) != 0) {
            rc = -1;
            e = errno;
        }
        if (close(l->fd) != 0 && rc == 0) {
            rc = -1;
            e = errno;
        }
    }
    free(l->buf);
    memset(l, 0, sizeof *l);
    l->fd = -1;
    l->rec = (size_t)-1;
    if (rc != 0) {
        errno = e;
    }
    return rc;
}
