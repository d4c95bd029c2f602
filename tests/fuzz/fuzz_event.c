/*
 * fuzz_event - dat_event_t as the POSIX agent receives it (agent_main.c
 * on_event): decode, then strcmp() of `kind` against "end" and "abort" and
 * (as a log line would) the length of `reason`.  With FUZZ_GUARD=0 this is the
 * receiver without dat_lcm_event_ok(): lcm-gen's string decoder neither
 * terminates nor checks the strings (tests/fuzz/repro/event/).
 */
#include <string.h>

#include "dat_event_t.h"
#include "dat_lcm_guard.h"
#include "fuzz_common.h"

int FUZZ_ENTRY(const uint8_t *data, size_t size)
{
    if (size > FUZZ_MAX_MSG) {
        return 0;
    }
#if FUZZ_GUARD
    if (!dat_lcm_event_ok(data, size)) {
        return 0;
    }
#endif
    dat_event_t msg;
    int used = dat_event_t_decode(data, 0, (int)size, &msg);
    if (used < 0) {
        return 0;
    }
#if FUZZ_GUARD
    FUZZ_ASSERT(used == (int)size);
#endif
    int stop = 0;
    if (msg.run == 7) {
        if (strcmp(msg.kind, "end") == 0) {
            stop = 1;
        } else if (strcmp(msg.kind, "abort") == 0) {
            stop = 2;
        }
    }
    size_t rl = strlen(msg.reason);
    FUZZ_ASSERT(rl < size);
    fuzz_sink = stop;
    dat_event_t_decode_cleanup(&msg);
    return 0;
}
