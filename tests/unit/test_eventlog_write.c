/* test_eventlog_write.c - CMocka tests of sil/eventlog_write.c.
 *
 * dat-batch writes its log.lcm with evlog_* instead of liblcm's
 * lcm_eventlog_write_event().  The files must be the same byte for byte:
 * here both write the same random events (channels of 0 to 300 bytes, data
 * of 0 to 5000 bytes, timestamps anywhere in int64, among them negative
 * ones) into two files, with buffers small enough that evlog flushes in
 * the middle of the sequence, and the files are compared; liblcm then reads
 * evlog's file back.  Also: an event begun and not ended is not written,
 * one that can never fit is refused with EMSGSIZE, a failing write
 * (/dev/full) is reported by evlog_flush and evlog_close, and a write that
 * fails part-way (a file size limit) leaves the file ending with the last
 * whole event that reached it, and loses nothing once writing works again. */
#include <errno.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <signal.h>
#include <fcntl.h>
#include <sys/resource.h>
#include <sys/time.h>
#include <unistd.h>

#include <cmocka.h>

#include <lcm/eventlog.h>

#include "eventlog_write.h"
#include "unit_rng.h"

static uint64_t rng = 0x2545f4914f6cdd1du;

static uint64_t next_u64(void) { return unit_rng_next(&rng); }

typedef struct {
    char prefix[160], name[160];
    size_t plen, nlen;
    uint8_t data[5000];
    size_t dlen;
    int64_t timestamp;
} event_t;

static void random_event(event_t *e)
{
    e->plen = next_u64() % 160;
    e->nlen = 1 + next_u64() % 140; /* a channel of at least one byte: liblcm reads no empty one */
    for (size_t k = 0; k < e->plen; ++k) {
        e->prefix[k] = (char)(' ' + next_u64() % 95);
    }
    for (size_t k = 0; k < e->nlen; ++k) {
        e->name[k] = (char)(' ' + next_u64() % 95);
    }
    e->dlen = next_u64() % 8 == 0 ? 0 : next_u64() % sizeof e->data;
    for (size_t k = 0; k < e->dlen; ++k) {
        e->data[k] = (uint8_t)next_u64();
    }
    e->timestamp = (int64_t)next_u64();
}

static char *read_file(const char *path, size_t *len)
{
    FILE *f = fopen(path, "rb");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *b = malloc((size_t)n + 1);
    assert_non_null(b);
    assert_int_equal(fread(b, 1, (size_t)n, f), (size_t)n);
    fclose(f);
    *len = (size_t)n;
    return b;
}

static void tmp_path(char *buf, size_t len, const char *what)
{
    const char *dir = getenv("TMPDIR");
    snprintf(buf, len, "%s/test_eventlog_write-%ld-%s.lcm", dir && *dir ? dir : "/tmp", (long)getpid(), what);
}

/* Reads path with liblcm: the events must be numbered 0, 1, 2, ...; with
 * len >= 0 each must also have len bytes of data filled with its number.
 * Returns how many there are. */
static int count_events(const char *path, int32_t len)
{
    lcm_eventlog_t *in = lcm_eventlog_create(path, "r");
    assert_non_null(in);
    int count = 0;
    for (lcm_eventlog_event_t *ev; (ev = lcm_eventlog_read_next_event(in)) != NULL; ++count) {
        assert_int_equal(ev->eventnum, count);
        if (len >= 0) {
            assert_int_equal(ev->datalen, len);
            assert_int_equal(((const uint8_t *)ev->data)[0], (uint8_t)count);
        }
        lcm_eventlog_free_event(ev);
    }
    lcm_eventlog_destroy(in);
    return count;
}

/* The same events through liblcm and through evlog with buffer size cap. */
static void compare_with_liblcm(size_t cap, int events)
{
    char ref_path[512], got_path[512];
    tmp_path(ref_path, sizeof ref_path, "ref");
    tmp_path(got_path, sizeof got_path, "got");
    lcm_eventlog_t *ref = lcm_eventlog_create(ref_path, "w");
    assert_non_null(ref);
    evlog_t got;
    assert_int_equal(evlog_open(&got, got_path, cap), 0);
    static event_t e;
    int flushes_due = 0;
    for (int k = 0; k < events; ++k) {
        random_event(&e);
        if (EVLOG_HEADER + e.plen + e.nlen + e.dlen > cap) {
            e.dlen = 0; /* fits: cap >= header + 300 */
        }
        char ch[320];
        memcpy(ch, e.prefix, e.plen);
        memcpy(ch + e.plen, e.name, e.nlen);
        ch[e.plen + e.nlen] = '\0';
        lcm_eventlog_event_t le = {0};
        le.timestamp = e.timestamp;
        le.channellen = (int32_t)(e.plen + e.nlen);
        le.channel = ch;
        le.datalen = (int32_t)e.dlen;
        le.data = e.data;
        assert_int_equal(lcm_eventlog_write_event(ref, &le), 0);
        flushes_due += got.cap - got.len < EVLOG_HEADER + e.plen + e.nlen + e.dlen;
        uint8_t *d = evlog_begin(&got, e.prefix, e.plen, e.name, e.nlen, e.dlen);
        assert_non_null(d);
        memcpy(d, e.data, e.dlen);
        evlog_end(&got, e.timestamp, e.dlen);
    }
    lcm_eventlog_destroy(ref);
    assert_int_equal(evlog_close(&got), 0);
    if (cap < 100000) {
        assert_true(flushes_due > 10); /* the buffer was written in the middle of the sequence */
    }
    size_t rl, gl;
    char *rb = read_file(ref_path, &rl), *gb = read_file(got_path, &gl);
    assert_int_equal(gl, rl);
    assert_memory_equal(gb, rb, rl);
    /* and liblcm reads evlog's file back, event by event */
    assert_int_equal(count_events(got_path, -1), events);
    free(rb);
    free(gb);
    unlink(ref_path);
    unlink(got_path);
}

static void test_small_buffer(void **state)
{
    (void)state;
    compare_with_liblcm(EVLOG_HEADER + 300 + 5000, 400);
}

static void test_large_buffer(void **state)
{
    (void)state;
    compare_with_liblcm((size_t)1 << 20, 400);
}

static void test_tiny_buffer(void **state)
{
    (void)state;
    compare_with_liblcm(EVLOG_HEADER + 300, 300); /* data-less events only: one per flush */
}

static void test_begin_without_end(void **state)
{
    (void)state;
    char path[512];
    tmp_path(path, sizeof path, "abandon");
    evlog_t l;
    assert_int_equal(evlog_open(&l, path, 4096), 0);
    uint8_t *d = evlog_begin(&l, "DAT_1_", 6, "TRUTH", 5, 100);
    assert_non_null(d);
    memset(d, 0xab, 100);
    d = evlog_begin(&l, "DAT_1_", 6, "EVENT", 5, 3); /* the first is dropped */
    assert_non_null(d);
    memcpy(d, "end", 3);
    evlog_end(&l, 42, 3);
    evlog_end(&l, 43, 3); /* nothing begun: no effect */
    assert_int_equal(evlog_close(&l), 0);
    size_t len;
    char *b = read_file(path, &len);
    assert_int_equal(len, EVLOG_HEADER + 11 + 3);
    const uint8_t head[EVLOG_HEADER] = {0xed, 0xa1, 0xda, 0x01, 0, 0, 0, 0, 0, 0, 0, 0,
                                        0,    0,    0,    0,    0, 0, 0, 42, 0, 0, 0, 11, 0, 0, 0, 3};
    assert_memory_equal(b, head, sizeof head);
    assert_memory_equal(b + EVLOG_HEADER, "DAT_1_EVENTend", 14);
    free(b);
    unlink(path);
}

static void test_too_large(void **state)
{
    (void)state;
    char path[512];
    tmp_path(path, sizeof path, "large");
    evlog_t l;
    assert_int_equal(evlog_open(&l, path, 256), 0);
    errno = 0;
    assert_null(evlog_begin(&l, "DAT_1_", 6, "TRUTH", 5, 256 - EVLOG_HEADER - 11 + 1));
    assert_int_equal(errno, EMSGSIZE);
    assert_non_null(evlog_begin(&l, "DAT_1_", 6, "TRUTH", 5, 256 - EVLOG_HEADER - 11));
    assert_int_equal(evlog_close(&l), 0);
    unlink(path);
}

static void test_write_error(void **state)
{
    (void)state;
    if (access("/dev/full", W_OK) != 0) {
        skip();
    }
    evlog_t l;
    assert_int_equal(evlog_open(&l, "/dev/full", 4096), 0);
    uint8_t *d = evlog_begin(&l, "C", 1, "", 0, 10);
    assert_non_null(d);
    memset(d, 1, 10);
    evlog_end(&l, 1, 10);
    errno = 0;
    assert_int_equal(evlog_flush(&l), -1);
    assert_int_equal(errno, ENOSPC);
    /* a full buffer's next event needs a flush, which fails too */
    errno = 0;
    assert_null(evlog_begin(&l, "C", 1, "", 0, 4096 - EVLOG_HEADER - 1));
    assert_int_equal(errno, ENOSPC);
    errno = 0;
    assert_int_equal(evlog_close(&l), -1);
    assert_int_equal(errno, ENOSPC);
}

static void add_events(evlog_t *l, int from, int count, size_t len)
{
    for (int k = from; k < from + count; ++k) {
        uint8_t *d = evlog_begin(l, "DAT_1_", 6, "TRUTH", 5, len);
        assert_non_null(d);
        memset(d, k, len);
        evlog_end(l, 1000 + k, len);
    }
}

static void test_partial_write(void **state)
{
    (void)state;
    char path[512];
    tmp_path(path, sizeof path, "partial");
    const size_t len = 100, ev = EVLOG_HEADER + 11 + 100; /* 139 bytes an event */
    evlog_t l;
    assert_int_equal(evlog_open(&l, path, 4096), 0);
    add_events(&l, 0, 5, len);
    assert_int_equal(evlog_flush(&l), 0);
    /* a file size limit of 1000 bytes: the next 5 events (to 1390 bytes)
     * are written up to byte 1000, then the write fails with EFBIG */
    struct rlimit old, lim;
    assert_int_equal(getrlimit(RLIMIT_FSIZE, &old), 0);
    lim = old;
    lim.rlim_cur = 1000;
    void (*old_handler)(int) = signal(SIGXFSZ, SIG_IGN);
    assert_int_equal(setrlimit(RLIMIT_FSIZE, &lim), 0);
    add_events(&l, 5, 5, len);
    errno = 0;
    int rc = evlog_flush(&l);
    int err = errno;
    assert_int_equal(setrlimit(RLIMIT_FSIZE, &old), 0);
    assert_int_equal(rc, -1);
    assert_int_equal(err, EFBIG);
    /* the file ends with the 7th event, the last whole one within the
     * limit (at 973 bytes), not in the middle of the 8th, and not with the
     * 5th (the previous flush) */
    size_t flen;
    free(read_file(path, &flen));
    assert_int_equal(flen, 7 * ev);
    assert_int_equal(count_events(path, (int32_t)len), 7);
    /* a second failing flush (the limit still there) keeps them */
    assert_int_equal(setrlimit(RLIMIT_FSIZE, &lim), 0);
    errno = 0;
    rc = evlog_flush(&l);
    err = errno;
    assert_int_equal(setrlimit(RLIMIT_FSIZE, &old), 0);
    assert_int_equal(rc, -1);
    assert_int_equal(err, EFBIG);
    free(read_file(path, &flen));
    assert_int_equal(flen, 7 * ev);
    signal(SIGXFSZ, old_handler);
    /* the limit gone, nothing is lost and nothing written twice */
    add_events(&l, 10, 2, len);
    assert_int_equal(evlog_close(&l), 0);
    free(read_file(path, &flen));
    assert_int_equal(flen, 12 * ev);
    assert_int_equal(count_events(path, (int32_t)len), 12);
    unlink(path);
}

/* A flush under a file size limit of limit bytes, after 5 events of 139 bytes
 * already in the file and 5 more buffered: the file's length after it */
static size_t flush_under_limit(evlog_t *l, const char *path, rlim_t limit)
{
    add_events(l, 0, 5, 100);
    assert_int_equal(evlog_flush(l), 0);
    add_events(l, 5, 5, 100);
    struct rlimit old, lim;
    assert_int_equal(getrlimit(RLIMIT_FSIZE, &old), 0);
    lim = old;
    lim.rlim_cur = limit;
    void (*old_handler)(int) = signal(SIGXFSZ, SIG_IGN);
    assert_int_equal(setrlimit(RLIMIT_FSIZE, &lim), 0);
    errno = 0;
    int rc = evlog_flush(l);
    int err = errno;
    assert_int_equal(setrlimit(RLIMIT_FSIZE, &old), 0);
    signal(SIGXFSZ, old_handler);
    assert_int_equal(rc, -1);
    assert_int_equal(err, EFBIG);
    size_t flen;
    free(read_file(path, &flen));
    return flen;
}

/* A limit exactly at an event's end: the file keeps that event too (the 7th,
 * at 973 bytes), not only the one before. */
static void test_partial_write_at_an_event_end(void **state)
{
    (void)state;
    char path[512];
    tmp_path(path, sizeof path, "at-end");
    const size_t ev = EVLOG_HEADER + 11 + 100;
    evlog_t l;
    assert_int_equal(evlog_open(&l, path, 4096), 0);
    assert_int_equal(flush_under_limit(&l, path, 7 * ev), 7 * ev);
    assert_int_equal(count_events(path, 100), 7);
    assert_int_equal(evlog_close(&l), 0);
    assert_int_equal(count_events(path, 100), 10);
    unlink(path);
}

/* A write that gets only one byte of the next event into the file: that byte
 * is cut off again (the file ends with the 5th event) and written once, with
 * its event, when writing works again. */
static void test_partial_write_of_one_byte(void **state)
{
    (void)state;
    char path[512];
    tmp_path(path, sizeof path, "one-byte");
    const size_t ev = EVLOG_HEADER + 11 + 100;
    evlog_t l;
    assert_int_equal(evlog_open(&l, path, 4096), 0);
    assert_int_equal(flush_under_limit(&l, path, 5 * ev + 1), 5 * ev);
    assert_int_equal(evlog_close(&l), 0);
    size_t flen;
    free(read_file(path, &flen));
    assert_int_equal(flen, 10 * ev);
    assert_int_equal(count_events(path, 100), 10);
    unlink(path);
}

/* The read end of the pipe test_interrupted_write writes to, drained by its
 * SIGALRM handler into drained[] */
static int drain_fd = -1;
static uint8_t drained[1 << 20];
static volatile size_t ndrained;

static void drain_pipe(int sig)
{
    (void)sig;
    int e = errno;
    ssize_t r;
    while (ndrained < sizeof drained && (r = read(drain_fd, drained + ndrained, sizeof drained - ndrained)) > 0) {
        ndrained += (size_t)r;
    }
    errno = e;
}

/* A write(2) interrupted by a signal before it wrote anything (EINTR: here a
 * full pipe, and a SIGALRM every 20 ms, without SA_RESTART, whose handler
 * empties it) is retried: the flush succeeds and every byte arrives once. */
static void test_interrupted_write(void **state)
{
    (void)state;
    char path[512];
    tmp_path(path, sizeof path, "eintr");
    evlog_t l;
    assert_int_equal(evlog_open(&l, path, 1 << 18), 0);
    unlink(path);
    int pfd[2];
    assert_int_equal(pipe(pfd), 0);
    assert_int_equal(fcntl(pfd[0], F_SETFL, O_NONBLOCK), 0);
    assert_int_equal(dup2(pfd[1], l.fd), l.fd); /* evlog writes to the pipe */
    close(pfd[1]);
    drain_fd = pfd[0];
    ndrained = 0;
    /* the pipe full before the flush: its first write(2) blocks at once */
    size_t prefill = 0;
    assert_int_equal(fcntl(l.fd, F_SETFL, O_NONBLOCK), 0);
    for (ssize_t w; (w = write(l.fd, "p", 1)) == 1;) {
        prefill++;
    }
    assert_int_equal(errno, EAGAIN);
    assert_int_equal(fcntl(l.fd, F_SETFL, 0), 0);
    add_events(&l, 0, 1000, 100); /* 139000 bytes, over twice a pipe's 64 KiB */
    const size_t want = l.len;
    struct sigaction sa, old_sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = drain_pipe; /* (no SA_RESTART: the blocked write fails with EINTR) */
    assert_int_equal(sigaction(SIGALRM, &sa, &old_sa), 0);
    struct itimerval it = {{0, 20000}, {0, 20000}}, off = {{0, 0}, {0, 0}};
    assert_int_equal(setitimer(ITIMER_REAL, &it, NULL), 0);
    int rc = evlog_flush(&l);
    assert_int_equal(setitimer(ITIMER_REAL, &off, NULL), 0);
    assert_int_equal(sigaction(SIGALRM, &old_sa, NULL), 0);
    assert_int_equal(rc, 0);
    drain_pipe(0);
    assert_int_equal(ndrained, prefill + want);
    for (size_t k = 0; k < prefill; ++k) {
        assert_int_equal(drained[k], 'p');
    }
    const uint8_t magic[4] = {0xed, 0xa1, 0xda, 0x01};
    assert_memory_equal(drained + prefill, magic, 4);
    assert_int_equal(drained[prefill + want - 1], (uint8_t)(999 & 0xff));
    assert_int_equal(evlog_close(&l), 0);
    close(pfd[0]);
}

static void test_open_error(void **state)
{
    (void)state;
    evlog_t l;
    errno = 0;
    assert_int_equal(evlog_open(&l, "/nonexistent-dir/log.lcm", 4096), -1);
    assert_int_equal(errno, ENOENT);
    assert_null(l.buf);
    assert_int_equal(evlog_close(&l), 0); /* closing what did not open is harmless */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_small_buffer),  cmocka_unit_test(test_large_buffer),
        cmocka_unit_test(test_tiny_buffer),   cmocka_unit_test(test_begin_without_end),
        cmocka_unit_test(test_too_large),     cmocka_unit_test(test_write_error),
        cmocka_unit_test(test_partial_write), cmocka_unit_test(test_open_error),
        cmocka_unit_test(test_partial_write_at_an_event_end), cmocka_unit_test(test_partial_write_of_one_byte),
        cmocka_unit_test(test_interrupted_write),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
