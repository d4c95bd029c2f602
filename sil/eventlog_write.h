/*
 * eventlog_write.h - writes an LCM event log (the file format of
 * lcm-logger and lcm_eventlog_write_event()) from a buffer of its own, for
 * dat-batch's log writer.
 *
 * Each event is the record lcm_eventlog_write_event() (LCM 1.3) writes:
 * the magic 0xEDA1DA01 (int32), the event number (int64, 0, 1, 2, ... in
 * file order), the timestamp (int64, us), the channel's length and the
 * data's length (int32), all big-endian, then the channel's bytes (no NUL)
 * and the data.  liblcm writes these seven fields with seven fwrite()
 * calls; here the record is built in place, the data can be encoded
 * straight into it, and the buffer goes to the file with write(2) when it
 * is full and at evlog_flush().  tests/unit/test_eventlog_write.c compares
 * the file's bytes with liblcm's on random events.
 */
#ifndef SIL_EVENTLOG_WRITE_H
#define SIL_EVENTLOG_WRITE_H

#include <stddef.h>
#include <stdint.h>
#include <sys/types.h>

#define EVLOG_HEADER 28 /* bytes before the channel */

typedef struct {
    int fd;            /* -1: not open */
    uint8_t *buf;      /* cap bytes */
    size_t len;        /* bytes buffered */
    size_t cap;
    size_t rec;        /* offset of the event begun (evlog_begin), or (size_t)-1 */
    size_t data;       /* offset of its data */
    int64_t eventnum;  /* of the next event */
    off_t written;     /* bytes in the file: whole events (see evlog_flush) */
    size_t skip;       /* bytes at the start of buf that end an event begun in
                        * the file (only after a file that cannot be cut) */
} evlog_t;

/* Creates (or truncates) path with mode 0666 & ~umask, as fopen(path, "w")
 * does, and a buffer of cap bytes (touched here, so that its page faults
 * are not taken while writing).  Returns 0, or -1 with errno set. */
int evlog_open(evlog_t *l, const char *path, size_t cap);

/* Begins an event on the channel prefix + name with up to maxdata bytes of
 * data: writes the channel, makes room (flushing the buffer if needed) and
 * returns where the data go.  NULL with errno set if the buffer could not
 * be written, or with EMSGSIZE if the event can never fit in the buffer. */
uint8_t *evlog_begin(evlog_t *l, const char *prefix, size_t plen, const char *name, size_t nlen,
                     size_t maxdata);

/* Ends the event begun: datalen (<= its maxdata) bytes were written at the
 * pointer evlog_begin returned.  An event begun and not ended is not in the
 * file (the next evlog_begin starts over). */
void evlog_end(evlog_t *l, int64_t timestamp, size_t datalen);

/* Writes what is buffered (no fsync, like fflush).  0, or -1 with errno.
 * A write that fails part-way through the buffer (a full disk, a file
 * size limit) leaves the file ending with the last whole event that
 * reached it: the part of an event written after it is cut off again with
 * ftruncate(2), and that event and the ones after it stay buffered, so a
 * later flush that succeeds writes them after it.  A file that cannot be
 * cut (not a regular file) keeps the part written, and only the rest stays
 * buffered. */
int evlog_flush(evlog_t *l);

/* Flushes, closes the file and frees the buffer.  0, or -1 with errno if
 * the flush or close(2) failed (the buffer is freed and the file closed in
 * any case). */
int evlog_close(evlog_t *l);

#endif /* SIL_EVENTLOG_WRITE_H */
