/* Prints "<type> <fingerprint as signed decimal>" for every generated C type,
 * sorted by name, for comparison with the Java classes in the spy jar. */
#include <inttypes.h>
#include <stdio.h>

#include "dat_command_t.h"
#include "dat_event_t.h"
#include "dat_filter_t.h"
#include "dat_hello_t.h"
#include "dat_rtstats_t.h"
#include "dat_sensor_t.h"
#include "dat_truth_t.h"

int main(void)
{
    printf("dat.command_t %" PRId64 "\n", __dat_command_t_get_hash());
    printf("dat.event_t %" PRId64 "\n", __dat_event_t_get_hash());
    printf("dat.filter_t %" PRId64 "\n", __dat_filter_t_get_hash());
    printf("dat.hello_t %" PRId64 "\n", __dat_hello_t_get_hash());
    printf("dat.rtstats_t %" PRId64 "\n", __dat_rtstats_t_get_hash());
    printf("dat.sensor_t %" PRId64 "\n", __dat_sensor_t_get_hash());
    printf("dat.truth_t %" PRId64 "\n", __dat_truth_t_get_hash());
    return 0;
}
