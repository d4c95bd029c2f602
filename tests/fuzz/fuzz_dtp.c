/*
 * fuzz_dtp - what arrives at an agent's or the plant's inbox socket: UDP
 * packets in LCM's udpm short-message format (LC02 magic, sequence number,
 * NUL-terminated channel, payload), parsed by dtp_recv() (sil/transport.c),
 * then routed by channel name as agent_main.c and plant_main.c dispatch()
 * do, into the decoder harnesses of this directory (linked in under other
 * names): SENSOR_/FILTER_/EVENT for the agent, COMMAND_/HELLO/RTSTATS_ for
 * the plant, with the run prefix "DAT_7_"; anything else is rejected.
 *
 * Input: up to DTP_RX_BATCH packets, each as a 2-byte big-endian length and
 * that many bytes (a length beyond DTP_MAX_PKT marks the packet truncated, as
 * recvmmsg's MSG_TRUNC does).  The endpoint's socket is one end of an
 * AF_UNIX datagram socketpair that nobody writes to: no network is used.
 */
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#include "dat_rtstats_t.h"
#include "fuzz_common.h"
#include "transport.h"

int fuzz_one_sensor(const uint8_t *data, size_t size);
int fuzz_one_filter(const uint8_t *data, size_t size);
int fuzz_one_event(const uint8_t *data, size_t size);
int fuzz_one_hello(const uint8_t *data, size_t size);
int fuzz_one_command(const uint8_t *data, size_t size);

static dtp_t ep;
static int fds[2] = {-1, -1};
static const char prefix[] = "DAT_7_";

static void on_rtstats(const void *data, size_t size)
{
    dat_rtstats_t m;
    int used = dat_rtstats_t_decode(data, 0, (int)size, &m);
    if (used < 0 || used != (int)size || m.run != 7 || m.agent < 0 || m.agent >= 4) {
        return;
    }
    fuzz_sink = (int)(m.periods & 1);
}

static void dispatch(const char *channel, const uint8_t *data, size_t len)
{
    FUZZ_ASSERT(strlen(channel) <= 63);
    if (strncmp(channel, prefix, sizeof prefix - 1) != 0) {
        return;
    }
    const char *rest = channel + sizeof prefix - 1;
    if (strncmp(rest, "SENSOR_", 7) == 0) {
        fuzz_one_sensor(data, len);
    } else if (strncmp(rest, "FILTER_", 7) == 0) {
        fuzz_one_filter(data, len);
    } else if (strcmp(rest, "EVENT") == 0) {
        fuzz_one_event(data, len);
    } else if (strncmp(rest, "COMMAND_", 8) == 0) {
        fuzz_one_command(data, len);
    } else if (strcmp(rest, "HELLO") == 0) {
        fuzz_one_hello(data, len);
    } else if (strncmp(rest, "RTSTATS_", 8) == 0) {
        on_rtstats(data, len);
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (fds[0] < 0) {
        FUZZ_ASSERT(socketpair(AF_UNIX, SOCK_DGRAM | SOCK_NONBLOCK, 0, fds) == 0);
    }
    /* only what dtp_recv() reads (the struct holds ~3 MB of send/hold buffers) */
    ep.fd = fds[0];
    ep.yield = 0;
    ep.faults_on = 0;
    ep.received = ep.bad = 0;
    ep.rx_port = 1;
    ep.tap_port = -1;
    size_t pos = 0;
    int n = 0;
    while (n < DTP_RX_BATCH && size - pos >= 2) {
        size_t l = ((size_t)data[pos] << 8) | data[pos + 1];
        pos += 2;
        size_t avail = size - pos;
        size_t copy = l < avail ? l : avail;
        if (copy > DTP_MAX_PKT) {
            copy = DTP_MAX_PKT;
        }
        memcpy(ep.rx_buf[n], data + pos, copy);
        ep.rx_len[n] = copy;
        ep.rx_trunc[n] = l > DTP_MAX_PKT;
        pos += copy;
        n++;
    }
    ep.rx_n = n;
    ep.rx_next = 0;
    const char *ch;
    const void *d;
    size_t l;
    int got, count = 0;
    while ((got = dtp_recv(&ep, 0, &ch, &d, &l)) > 0) {
        /* the payload lies inside the packet's buffer, after the channel */
        FUZZ_ASSERT((const unsigned char *)d > (const unsigned char *)ch);
        FUZZ_ASSERT(l <= DTP_MAX_PKT);
        dispatch(ch, d, l);
        FUZZ_ASSERT(++count <= n);
    }
    FUZZ_ASSERT(got == 0);
    FUZZ_ASSERT(ep.received + ep.bad == n);
    return 0;
}
