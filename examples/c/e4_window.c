/* The paper's E4 run through railwear's C ABI: the plant at 15 m/s on the
 * variable-stiffness track, Dormand-Prince, advanced through the command
 * line's output grid (1 mm of track); prints position xi [m], normal force
 * N [N] and abrasion rate w = -T eps [N] in the evaluation window 5-7 m,
 * each with %.17g so that the numbers read back bit for bit.
 *
 * Build (from the repository root, after `cargo build -p railwear-capi`):
 *   cc -std=c11 -Wall -Wextra -Icrates/capi/include examples/c/e4_window.c \
 *      -Ltarget/debug -lrailwear_capi -Wl,-rpath,$PWD/target/debug -o e4_window
 */
#include <stdio.h>
#include <stdlib.h>

#include "railwear.h"

/* Stops with the library's message when a call fails. */
static void check(RailwearStatus status, const char *what) {
    if (status != RAILWEAR_STATUS_OK) {
        fprintf(stderr, "%s failed (status %d): %s\n", what, (int)status, railwear_last_error());
        exit(1);
    }
}

int main(void) {
    RailwearScenario *scenario = NULL;
    RailwearPlant *plant = NULL;
    RailwearRun *run = NULL;

    /* A name that is not a scenario is an error with a message, not a crash. */
    if (railwear_scenario_load("no-such-scenario", &scenario) != RAILWEAR_STATUS_UNKNOWN_NAME) {
        fprintf(stderr, "expected RAILWEAR_STATUS_UNKNOWN_NAME\n");
        return 1;
    }
    fprintf(stderr, "as expected: %s\n", railwear_last_error());

    check(railwear_scenario_load("paper-e4", &scenario), "railwear_scenario_load");
    check(railwear_plant_new(scenario, &plant), "railwear_plant_new");
    railwear_scenario_free(scenario);

    /* The scenario's integrator (dopri5, rtol 1e-8): NULL and zeros. */
    check(railwear_run_new(plant, NULL, 0.0, 0.0, 0.0, &run), "railwear_run_new");

    size_t xi, n, w, count;
    check(railwear_plant_output_index(plant, "xi", &xi), "output xi");
    check(railwear_plant_output_index(plant, "N", &n), "output N");
    check(railwear_plant_output_index(plant, "w", &w), "output w");
    check(railwear_plant_output_count(plant, &count), "railwear_plant_output_count");

    double dt;
    size_t samples;
    check(railwear_plant_output_grid(plant, &dt, &samples), "railwear_plant_output_grid");

    double *out = malloc(count * sizeof *out);
    if (out == NULL) {
        return 1;
    }
    /* A buffer one short is refused, not overrun. */
    if (railwear_run_outputs(run, out, count - 1) != RAILWEAR_STATUS_BUFFER_TOO_SHORT) {
        fprintf(stderr, "expected RAILWEAR_STATUS_BUFFER_TOO_SHORT\n");
        return 1;
    }
    for (size_t k = 0; k < samples; k++) {
        check(railwear_run_advance_to(run, (double)k * dt), "railwear_run_advance_to");
        check(railwear_run_outputs(run, out, count), "railwear_run_outputs");
        if (out[xi] >= 5.0 && out[xi] <= 7.0) {
            printf("%.17g %.17g %.17g\n", out[xi], out[n], out[w]);
        }
    }
    free(out);
    railwear_run_free(run);
    railwear_plant_free(plant);
    return 0;
}
