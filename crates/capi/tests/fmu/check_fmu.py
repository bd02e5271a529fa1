#!/usr/bin/env python3
"""railwear.fmu driven by FMPy, the FMI client from PyPI (`make fmu-test`).

usage: check_fmu.py railwear.fmu CLI_TIMESERIES.csv FLEXIBLE.toml FLEXIBLE_REFERENCE.csv

1. `fmpy.simulate_fmu` at the communication step of the command line's
   output grid reproduces `railwear simulate --scenario paper-e4` on N and w
   over the E4 window (5 m to 7 m) to 1e-9 relative (of each signal's
   largest magnitude in the window).
2. fmi3GetFMUState / fmi3SetFMUState: a restored state gives the same
   continuation every time, and the continuation agrees with the run that
   was never interrupted to the integrator's tolerance.
3. A Python acceleration-feedback controller at 1 kHz drives the devices of
   paper-e7 through the input i_des, with the outputs watched at 15 kHz;
   prints the window statistics against the passive track (i_des = 0).
4. A flexible-track scenario (a shortened flexible-f3 as a TOML file, its
   devices under external control) given as the `scenario` parameter:
   `fmpy.simulate_fmu` reproduces `railwear_sim::run_built` (what `railwear
   simulate` runs) on N, w and z_t (the FMU's w_c - w_P) to 1e-9 relative;
   ddz_t, k_t, dk_t read NaN there; held at i_des = 1 A from Python, the
   devices' mean current i_act follows the first-order lag
   1 - exp(-t / tau) to 1e-5 A.

Prints one line per check and then "N passed, N failed".
"""
import csv
import math
import sys
import tomllib

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave

WINDOW = (5.0, 7.0)
RESULTS = []


def check(name, ok, detail):
    RESULTS.append(ok)
    print(f"{'PASS' if ok else 'FAIL'} {name}: {detail}")


def read_cli(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    data = np.array([[float(x) for x in r] for r in rows[1:]])
    return {name: data[:, i] for i, name in enumerate(header)}


def reproduces_the_cli(fmu_path, md, cli):
    step = md.defaultExperiment.stepSize
    stop = md.defaultExperiment.stopTime
    result = simulate_fmu(fmu_path, fmi_type="CoSimulation", start_time=0.0, stop_time=float(stop),
                          output_interval=float(step), output=["xi", "N", "w"])
    assert len(result) == len(cli["t"]), (len(result), len(cli["t"]))
    window = (cli["xi"] >= WINDOW[0]) & (cli["xi"] <= WINDOW[1])
    for name in ["N", "w"]:
        a = result[name][window]
        b = cli[name][window]
        scale = np.max(np.abs(b))
        err = np.max(np.abs(a - b)) / scale
        identical = int(np.sum(a == b))
        check(f"simulate_fmu reproduces the CLI's {name} in the E4 window", err <= 1e-9,
              f"max |FMU - CLI| / max |CLI| = {err:.3e} over {len(b)} samples "
              f"({identical} bit for bit), communication step {float(step):.6e} s")


def slave(md, unzipdir, name):
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    return fmu


def state_get_and_set(md, unzipdir, vr):
    fmu = slave(md, unzipdir, "state")
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    h = float(md.defaultExperiment.stepSize)
    t = 0.0
    outs = [vr["N"], vr["w"]]
    for k in range(150):
        fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
        t = (k + 1) * h
    state = fmu.getFMUState()
    t_saved = t

    def continue_for(n):
        nonlocal t
        values = []
        for k in range(n):
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            t = t_saved + (k + 1) * h
            values.append(fmu.getFloat64(outs))
        return np.array(values)

    straight = continue_for(150)
    fmu.setFMUState(state)
    t = t_saved
    first = continue_for(150)
    fmu.setFMUState(state)
    t = t_saved
    second = continue_for(150)
    fmu.freeFMUState(state)
    fmu.terminate()
    fmu.freeInstance()
    check("a restored FMU state continues the same way every time",
          np.array_equal(first, second), "two continuations from one saved state, bit for bit")
    scale = np.max(np.abs(straight), axis=0)
    err = np.max(np.abs(first - straight) / scale)
    # The restored run restarts its integrator (rtol 1e-8): agreement to
    # 1e-6 of each signal's size over the next 10 ms.
    check("the restored run agrees with the uninterrupted one", err < 1e-6,
          f"max relative difference {err:.3e} over 10 ms")


def feedback_loop(md, unzipdir, vr, gain):
    """Acceleration feedback F = gain * ddz_t realised by the damper where it
    can (F dz_t > 0), b = F / dz_t mapped to a current, clipped to [0, i_max];
    gain None: the passive track (i_des = 0)."""
    fmu = slave(md, unzipdir, "loop")
    fmu.setString([vr["scenario"]], ["paper-e7"])
    fmu.setBoolean([vr["external_control"]], [True])
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    b_min, b_max, i_max = fmu.getFloat64([vr["device_b_min"], vr["device_b_max"], vr["device_i_max"]])
    control_period = 1e-3
    monitor = 15
    h = control_period / monitor
    read = [vr["xi"], vr["w"], vr["ddz_t"], vr["dz_t"], vr["i_act"]]
    w_window = []
    max_current = 0.0
    for k in range(500):
        xi, w, acc, vel, i_act = fmu.getFloat64(read)
        demand = 0.0
        if gain is not None:
            force = gain * acc
            if force * vel > 0.0:
                fraction = (force / vel - b_min) / (b_max - b_min)
                demand = i_max * min(max(fraction, 0.0), 1.0)
        max_current = max(max_current, demand)
        fmu.setFloat64([vr["i_des"]], [demand])
        for j in range(1, monitor + 1):
            t = (k * monitor + j - 1) * h
            fmu.doStep(currentCommunicationPoint=t, communicationStepSize=(k * monitor + j) * h - t)
            xi, w = fmu.getFloat64([vr["xi"], vr["w"]])
            if WINDOW[0] <= xi <= WINDOW[1]:
                w_window.append(w)
    fmu.terminate()
    fmu.freeInstance()
    a = np.abs(np.array(w_window))
    return {"mean": float(np.mean(a)), "max": float(np.max(a)), "rms": float(np.sqrt(np.mean(a * a))),
            "samples": len(a), "max_current": max_current, "device": (b_min, b_max, i_max)}


def readme_example(cli):
    """Runs the README's FMPy block (in the repository root, where `make fmu`
    writes railwear.fmu) and compares its result with the CLI's run."""
    with open("README.md", encoding="utf-8") as f:
        readme = f.read()
    blocks = [b.split("```")[0] for b in readme.split("```python\n")[1:]]
    block = next(b for b in blocks if "railwear.fmu with FMPy" in b)
    namespace = {}
    exec(compile(block, "README.md (FMPy example)", "exec"), namespace)
    result, window = namespace["result"], namespace["window"]
    cli_window = (cli["xi"] >= WINDOW[0]) & (cli["xi"] <= WINDOW[1])
    a = np.max(np.abs(result["w"][window]))
    b = np.max(np.abs(cli["w"][cli_window]))
    check("the README's FMPy example runs and gives the CLI's window max of |w|",
          abs(a - b) <= 1e-9 * b, f"{float(a)!r} N against {float(b)!r} N")


def flexible_track(fmu_path, md, unzipdir, vr, toml_path, reference_csv):
    ref = read_cli(reference_csv)
    dt = float(ref["t"][1] - ref["t"][0])
    stop = float(ref["t"][-1])
    result = simulate_fmu(fmu_path, fmi_type="CoSimulation", start_time=0.0, stop_time=stop,
                          output_interval=dt,
                          start_values={"scenario": toml_path, "external_control": True},
                          output=["xi", "N", "w", "z_t", "k_t", "dk_t", "ddz_t"])
    check("simulate_fmu runs the flexible scenario on the CLI's output grid",
          len(result) == len(ref["t"]), f"{len(result)} samples, CLI {len(ref['t'])}")
    n = min(len(result), len(ref["t"]))
    for name in ["N", "w", "z_t"]:
        a = result[name][:n]
        b = ref[name][:n]
        err = np.max(np.abs(a - b)) / np.max(np.abs(b))
        identical = int(np.sum(a == b))
        check(f"the flexible track's {name} through the FMU is the CLI's", err <= 1e-9,
              f"max |FMU - CLI| / max |CLI| = {err:.3e} over {n} samples ({identical} bit for bit)")
    missing = all(bool(np.all(np.isnan(result[name]))) for name in ["k_t", "dk_t", "ddz_t"])
    check("outputs without a flexible counterpart read NaN", missing, "ddz_t, k_t, dk_t")

    with open(toml_path, "rb") as f:
        tau = tomllib.load(f)["model"]["track"]["flexible"]["devices"][0]["device"]["time_constant"]
    fmu = slave(md, unzipdir, "flexible")
    fmu.setString([vr["scenario"]], [toml_path])
    fmu.setBoolean([vr["external_control"]], [True])
    fmu.enterInitializationMode(startTime=0.0)
    fmu.exitInitializationMode()
    fmu.setFloat64([vr["i_des"]], [1.0])
    worst = 0.0
    forces = []
    for k in range(300):
        fmu.doStep(currentCommunicationPoint=k * dt, communicationStepSize=(k + 1) * dt - k * dt)
        i_act, force = fmu.getFloat64([vr["i_act"], vr["F_act"]])
        worst = max(worst, abs(i_act - (1.0 - math.exp(-(k + 1) * dt / tau))))
        forces.append(force)
    fmu.terminate()
    fmu.freeInstance()
    # Dormand-Prince/Radau5 at the scenario's rtol on a smooth exponential:
    # 1e-5 A is far above the integrator's error and far below the 0.8 A
    # the current rises by.
    check("i_des drives every device of the flexible track (i_act follows the lag)",
          worst < 1e-5 and max(abs(f) for f in forces) > 0.0,
          f"max |i_act - (1 - exp(-t/tau))| = {worst:.2e} A over 20 ms (tau {tau * 1e3:.2f} ms), "
          f"max |F_act| (sum over devices) {max(abs(f) for f in forces):.1f} N")


def main():
    fmu_path, cli_csv, flexible_toml, flexible_csv = sys.argv[1:5]
    md = read_model_description(fmu_path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = extract(fmu_path)
    cli = read_cli(cli_csv)
    reproduces_the_cli(fmu_path, md, cli)
    readme_example(cli)
    state_get_and_set(md, unzipdir, vr)
    passive = feedback_loop(md, unzipdir, vr, None)
    controlled = feedback_loop(md, unzipdir, vr, -100.0)
    change = 100.0 * (controlled["max"] / passive["max"] - 1.0)
    for name, r in [("passive (i_des = 0)", passive), ("feedback -100 kg, 1 kHz", controlled)]:
        print(f"     {name:<24} window |w| mean {r['mean']:.6f} N  max {r['max']:.6f} N  "
              f"rms {r['rms']:.6f} N  ({r['samples']} samples, max i_des {r['max_current']:.4f} A)")
    ok = (controlled["samples"] == passive["samples"] == 2001 and controlled["max_current"] > 0.0
          and all(math.isfinite(r[k]) for r in (passive, controlled) for k in ("mean", "max", "rms")))
    check("a Python acceleration-feedback loop drives the devices through i_des", ok,
          f"device b_min {controlled['device'][0]:.4g} N s/m, b_max {controlled['device'][1]:.4g} N s/m, "
          f"i_max {controlled['device'][2]:.4g} A; window max of |w| {change:+.2f} % against passive")
    flexible_track(fmu_path, md, unzipdir, vr, flexible_toml, flexible_csv)
    passed = sum(RESULTS)
    print(f"{passed} passed, {len(RESULTS) - passed} failed")
    sys.exit(0 if passed == len(RESULTS) else 1)


if __name__ == "__main__":
    main()
