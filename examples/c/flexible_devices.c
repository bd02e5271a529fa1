/* Semi-active devices at individual sleepers of the flexible track, driven
 * from C through railwear's C ABI.
 *
 * Usage: flexible_devices SCENARIO
 *   SCENARIO: a built-in name or a TOML file of a scenario with a flexible
 *   track ([model.track.flexible]) and device groups under it (such as
 *   `flexible-f3`; the test crates/capi/tests/c_example.rs gives it a
 *   shortened copy).
 *
 * Every device takes its current demand i_des [A] from the caller
 * (railwear_scenario_set_external_control). The run goes through the
 * command line's output grid; in the first half device 0 is held at 2 A
 * and device 1 at 0.5 A (railwear_run_set_device_current_demand), the
 * others at 0 A; from the half on every device at 1 A
 * (railwear_run_set_current_demand), then the last one back to 0 A. Each
 * sample prints t [s], N [N], and per device F_act[j] [N] and i_act[j]
 * [A], with %.17g so that the numbers read back bit for bit.
 *
 * Build (from the repository root, after `cargo build -p railwear-capi`):
 *   cc -std=c11 -Wall -Wextra -Icrates/capi/include examples/c/flexible_devices.c \
 *      -Ltarget/debug -lrailwear_capi -Wl,-rpath,$PWD/target/debug -o flexible_devices
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "railwear.h"

/* Stops with the library's message when a call fails. */
static void check(RailwearStatus status, const char *what) {
    if (status != RAILWEAR_STATUS_OK) {
        fprintf(stderr, "%s failed (status %d): %s\n", what, (int)status, railwear_last_error());
        exit(1);
    }
}

/* Stops unless the call failed with `expected` and a message containing `word`. */
static void expect(RailwearStatus status, RailwearStatus expected, const char *word,
                   const char *what) {
    if (status != expected || strstr(railwear_last_error(), word) == NULL) {
        fprintf(stderr, "%s: expected status %d naming `%s`, got %d: %s\n", what, (int)expected,
                word, (int)status, railwear_last_error());
        exit(1);
    }
    fprintf(stderr, "as expected: %s\n", railwear_last_error());
}

/* The index of the output named `prefix[j]`. */
static size_t device_output(const RailwearPlant *plant, const char *prefix, size_t j) {
    char name[64];
    snprintf(name, sizeof name, "%s[%zu]", prefix, j);
    size_t index;
    check(railwear_plant_output_index(plant, name, &index), name);
    return index;
}

/* Per-device calls on the lumped track are refused with their own status. */
static void lumped_is_refused(void) {
    RailwearScenario *scenario = NULL;
    RailwearPlant *plant = NULL;
    RailwearRun *run = NULL;
    check(railwear_scenario_load("paper-e7", &scenario), "load paper-e7");
    check(railwear_plant_new(scenario, &plant), "plant of paper-e7");
    railwear_scenario_free(scenario);
    size_t count = 99, sleeper;
    check(railwear_plant_device_count(plant, &count), "railwear_plant_device_count");
    if (count != 0) {
        fprintf(stderr, "the lumped plant has %zu devices at sleepers, expected 0\n", count);
        exit(1);
    }
    expect(railwear_plant_device_sleeper(plant, 0, &sleeper), RAILWEAR_STATUS_NOT_FLEXIBLE,
           "device 0", "railwear_plant_device_sleeper on the lumped track");
    check(railwear_run_new(plant, NULL, 0.0, 0.0, 0.0, &run), "run of paper-e7");
    expect(railwear_run_set_device_current_demand(run, 0, 1.0), RAILWEAR_STATUS_NOT_FLEXIBLE,
           "device 0", "railwear_run_set_device_current_demand on the lumped track");
    railwear_run_free(run);
    railwear_plant_free(plant);
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: %s SCENARIO\n", argv[0]);
        return 2;
    }
    RailwearScenario *scenario = NULL;
    RailwearPlant *plant = NULL;
    RailwearRun *run = NULL;

    check(railwear_scenario_load(argv[1], &scenario), "railwear_scenario_load");
    size_t external;
    check(railwear_scenario_set_external_control(scenario, &external),
          "railwear_scenario_set_external_control");
    check(railwear_plant_new(scenario, &plant), "railwear_plant_new");
    railwear_scenario_free(scenario);

    size_t devices;
    check(railwear_plant_device_count(plant, &devices), "railwear_plant_device_count");
    if (devices < 2 || devices != external) {
        fprintf(stderr, "%zu devices (%zu external): expected the same, at least 2\n", devices,
                external);
        return 1;
    }
    size_t *force = malloc(devices * sizeof *force);
    size_t *current = malloc(devices * sizeof *current);
    if (force == NULL || current == NULL) {
        return 1;
    }
    for (size_t k = 0; k < devices; k++) {
        size_t j;
        check(railwear_plant_device_sleeper(plant, k, &j), "railwear_plant_device_sleeper");
        fprintf(stderr, "device %zu at sleeper %zu\n", k, j);
        force[k] = device_output(plant, "F_act", j);
        current[k] = device_output(plant, "i_act", j);
    }
    size_t sleeper;
    expect(railwear_plant_device_sleeper(plant, devices, &sleeper), RAILWEAR_STATUS_OUT_OF_RANGE,
           "device index", "a device past the last");

    check(railwear_run_new(plant, NULL, 0.0, 0.0, 0.0, &run), "railwear_run_new");
    expect(railwear_run_set_device_current_demand(run, devices, 1.0),
           RAILWEAR_STATUS_OUT_OF_RANGE, "device index", "a demand past the last device");

    size_t n, count, samples;
    double dt;
    check(railwear_plant_output_index(plant, "N", &n), "output N");
    check(railwear_plant_output_count(plant, &count), "railwear_plant_output_count");
    check(railwear_plant_output_grid(plant, &dt, &samples), "railwear_plant_output_grid");
    double *out = malloc(count * sizeof *out);
    if (out == NULL) {
        return 1;
    }
    check(railwear_run_set_device_current_demand(run, 0, 2.0), "demand of device 0");
    check(railwear_run_set_device_current_demand(run, 1, 0.5), "demand of device 1");
    for (size_t k = 0; k < samples; k++) {
        double t = (double)k * dt;
        if (k == samples / 2) {
            check(railwear_run_set_current_demand(run, 1.0), "demand of every device");
            check(railwear_run_set_device_current_demand(run, devices - 1, 0.0),
                  "demand of the last device");
        }
        check(railwear_run_advance_to(run, t), "railwear_run_advance_to");
        check(railwear_run_outputs(run, out, count), "railwear_run_outputs");
        printf("%.17g %.17g", t, out[n]);
        for (size_t d = 0; d < devices; d++) {
            printf(" %.17g %.17g", out[force[d]], out[current[d]]);
        }
        printf("\n");
    }
    double held;
    check(railwear_run_device_current_demand(run, devices - 1, &held), "held demand");
    if (held != 0.0) {
        fprintf(stderr, "the last device holds %g A, expected 0\n", held);
        return 1;
    }
    free(out);
    free(force);
    free(current);
    railwear_run_free(run);
    railwear_plant_free(plant);

    lumped_is_refused();
    return 0;
}
