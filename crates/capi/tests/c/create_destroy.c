/* Every handle created and freed, every error path taken once, for
 * valgrind's leak check (crates/capi/tests/c_example.rs runs it). */
#include <stdio.h>
#include <stdlib.h>

#include "railwear.h"

#define CHECK(call)                                                            \
    do {                                                                       \
        RailwearStatus s_ = (call);                                            \
        if (s_ != RAILWEAR_STATUS_OK) {                                        \
            fprintf(stderr, "%s: %d %s\n", #call, (int)s_, railwear_last_error()); \
            return 1;                                                          \
        }                                                                      \
    } while (0)

#define EXPECT(call, status)                                                   \
    do {                                                                       \
        if ((call) != (status)) {                                              \
            fprintf(stderr, "%s: expected %s\n", #call, #status);              \
            return 1;                                                          \
        }                                                                      \
    } while (0)

int main(void) {
    for (int round = 0; round < 3; round++) {
        RailwearScenario *scenario = NULL;
        RailwearPlant *plant = NULL;
        RailwearRun *run = NULL;
        CHECK(railwear_scenario_load("paper-e7", &scenario));
        size_t devices = 0;
        CHECK(railwear_scenario_set_external_control(scenario, &devices));
        CHECK(railwear_scenario_set_speed(scenario, 20.0));
        CHECK(railwear_plant_new(scenario, &plant));
        CHECK(railwear_run_new(plant, "dopri5", 1e-6, 0.0, 0.0, &run));
        CHECK(railwear_run_advance_to(run, 1e-3));
        CHECK(railwear_run_set_current_demand(run, 0.5));
        CHECK(railwear_run_advance_to(run, 2e-3));
        CHECK(railwear_run_set_gain(run, -100.0));
        CHECK(railwear_run_advance_to(run, 3e-3));
        double v;
        CHECK(railwear_run_output(run, "N", &v));
        CHECK(railwear_run_state(run, "z_t", &v));
        char name[64];
        CHECK(railwear_plant_state_name(plant, 0, name, sizeof name));
        EXPECT(railwear_plant_state_name(plant, 0, name, 1), RAILWEAR_STATUS_BUFFER_TOO_SHORT);
        EXPECT(railwear_plant_output_name(plant, 9999, name, sizeof name), RAILWEAR_STATUS_OUT_OF_RANGE);
        EXPECT(railwear_run_output(run, "no-such-output", &v), RAILWEAR_STATUS_UNKNOWN_NAME);
        EXPECT(railwear_run_advance_to(run, 0.0), RAILWEAR_STATUS_OUT_OF_RANGE);
        EXPECT(railwear_run_advance_to(NULL, 1.0), RAILWEAR_STATUS_NULL_POINTER);
        EXPECT(railwear_run_new(plant, "euler", 0.0, 0.0, 0.0, &run), RAILWEAR_STATUS_UNKNOWN_NAME);
        EXPECT(railwear_scenario_from_toml("not = [toml", &scenario), RAILWEAR_STATUS_SCENARIO);
        EXPECT(railwear_scenario_from_file("/no/such/file.toml", &scenario), RAILWEAR_STATUS_SCENARIO);
        EXPECT(railwear_scenario_set_speed(NULL, 1.0), RAILWEAR_STATUS_NULL_POINTER);
        /* The flexible track's per-device calls on this lumped plant. */
        size_t sleepers;
        CHECK(railwear_plant_device_count(plant, &sleepers));
        EXPECT(railwear_plant_device_sleeper(plant, 0, &sleepers), RAILWEAR_STATUS_NOT_FLEXIBLE);
        EXPECT(railwear_run_set_device_current_demand(run, 0, 1.0), RAILWEAR_STATUS_NOT_FLEXIBLE);
        EXPECT(railwear_run_device_current_demand(run, 0, &v), RAILWEAR_STATUS_NOT_FLEXIBLE);
        EXPECT(railwear_plant_device_count(NULL, &sleepers), RAILWEAR_STATUS_NULL_POINTER);
        railwear_run_free(run);
        railwear_plant_free(plant);
        railwear_scenario_free(scenario);
    }
    railwear_run_free(NULL);
    railwear_plant_free(NULL);
    railwear_scenario_free(NULL);
    puts("ok");
    return 0;
}
