/* unit_stderr.h - what a function under test writes to stderr, captured:
 * unit_capture_start() sends fd 2 to a temporary file, unit_capture_end()
 * puts it back and returns what was written (up to 2047 bytes; valid until
 * the next capture).  Include after <cmocka.h>. */
#ifndef TESTS_UNIT_STDERR_H
#define TESTS_UNIT_STDERR_H

#include <stdio.h>
#include <unistd.h>

static char unit_captured[2048];
static int unit_saved_fd = -1;
static FILE *unit_cap;

static void unit_capture_start(void)
{
    fflush(stderr);
    unit_cap = tmpfile();
    assert_non_null(unit_cap);
    unit_saved_fd = dup(2);
    assert_true(unit_saved_fd >= 0);
    assert_true(dup2(fileno(unit_cap), 2) >= 0);
}

static const char *unit_capture_end(void)
{
    fflush(stderr);
    assert_true(dup2(unit_saved_fd, 2) >= 0);
    close(unit_saved_fd);
    rewind(unit_cap);
    const size_t n = fread(unit_captured, 1, sizeof unit_captured - 1, unit_cap);
    unit_captured[n] = '\0';
    fclose(unit_cap);
    return unit_captured;
}

#endif /* TESTS_UNIT_STDERR_H */
