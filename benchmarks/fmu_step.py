"""Cost of one co-simulation step of each plant FMU, through fmpy's ctypes binding.

For each FMU in fmus/ (default parameters, default internalStepSize, constant inputs):

* ``doStep``: microseconds per fmi2DoStep of 10 ms (the communication step of the car's
  system), nothing else in the timed loop (raw ctypes function, argtypes as fmpy sets them);
* ``set+get``: what a master adds per step for this FMU, timed on its own: fmi2SetReal /
  fmi2SetInteger of its inputs then fmi2GetReal of all its outputs (setting inputs
  invalidates the outputs, so the get really evaluates them), once with preallocated
  ctypes arrays and once through fmpy's ``FMU2Slave.setReal``/``setInteger``/``getReal``,
  which build the arrays and check the status in Python on every call;
* baseline: an empty ctypes round trip, fmi2GetReal of 0 variables on an instance whose
  outputs are up to date, i.e. the price of crossing Python -> C -> Python once.

Each figure is the median over ``--repeats`` runs of ``--steps`` calls, after a warm-up; the
kinds are interleaved run by run, and every doStep run starts from the same FMU state.
Run from the project root::

    python benchmarks/fmu_step.py [--json] [--steps 2000] [--repeats 15]
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import fmpy
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Integer, fmi2Real, fmi2ValueReference

ROOT = Path(__file__).resolve().parents[1]
STEP = 0.01  # s, communication step

#: constant inputs per FMU: a part-load operating point
INPUTS = {
    "Engine": {"pedal": 0.3, "loadTorque": 20.0},
    "TorqueConverter": {"impellerSpeed": 200.0, "turbineSpeed": 120.0},
    "Vehicle": {"gear": 3, "inputTorque": 80.0, "brakeForce": 0.0, "roadSlope": 0.01},
}


def machine() -> dict:
    info = {"cpu": platform.processor() or platform.machine(), "logical_cpus": os.cpu_count()}
    try:
        text = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        fields = dict(line.split(":", 1) for line in text.splitlines() if ":" in line)
        fields = {k.strip(): v.strip() for k, v in fields.items()}
        info["cpu"] = fields.get("Model name", info["cpu"])
        cores = int(fields.get("Core(s) per socket", 0)) * int(fields.get("Socket(s)", 0))
        info["cores"] = cores or None
        info["threads_per_core"] = int(fields.get("Thread(s) per core", 0)) or None
    except (OSError, subprocess.CalledProcessError, ValueError):
        pass
    info["os"] = platform.platform()
    info["python"] = platform.python_version()
    info["fmpy"] = fmpy.__version__
    return info


def timed(function, n: int, repeats: int) -> list[float]:
    """Microseconds per call of ``function(n)`` (which makes n calls), one value per repeat."""
    results = []
    for _ in range(repeats):
        start = time.perf_counter_ns()
        function(n)
        results.append((time.perf_counter_ns() - start) / n / 1000.0)
    return results


def bench_fmu(name: str, fmu_dir: Path, workdir: Path, steps: int, repeats: int, warmup: int) -> dict:
    fmu_path = fmu_dir / f"{name}.fmu"
    md = read_model_description(str(fmu_path))
    unzipdir = extract(str(fmu_path), unzipdir=str(workdir / name))
    variables = {v.name: v for v in md.modelVariables}
    slave = FMU2Slave(guid=md.guid, unzipDirectory=str(unzipdir),
                      modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    internal_step = next(float(v.start) for v in md.modelVariables if v.name == "internalStepSize")

    real_in = [(variables[n].valueReference, float(v)) for n, v in INPUTS[name].items()
               if variables[n].type == "Real"]
    int_in = [(variables[n].valueReference, int(v)) for n, v in INPUTS[name].items()
              if variables[n].type == "Integer"]
    outputs = [v.valueReference for v in md.modelVariables if v.causality == "output"]
    vr_real = (fmi2ValueReference * len(real_in))(*[vr for vr, _ in real_in])
    val_real = (fmi2Real * len(real_in))(*[v for _, v in real_in])
    vr_int = (fmi2ValueReference * len(int_in))(*[vr for vr, _ in int_in])
    val_int = (fmi2Integer * len(int_in))(*[v for _, v in int_in])
    vr_out = (fmi2ValueReference * len(outputs))(*outputs)
    val_out = (fmi2Real * len(outputs))()
    no_vr, no_val = (fmi2ValueReference * 1)(), (fmi2Real * 1)()

    # the raw ctypes functions (argtypes set by fmpy), without fmpy's Python-side status check
    do_step = slave._functions["fmi2DoStep"]
    set_real = slave._functions["fmi2SetReal"]
    set_integer = slave._functions["fmi2SetInteger"]
    get_real = slave._functions["fmi2GetReal"]
    c = slave.component
    clock = {"t": 0.0}

    def set_inputs():
        if real_in:
            assert set_real(c, vr_real, len(real_in), val_real) == 0
        if int_in:
            assert set_integer(c, vr_int, len(int_in), val_int) == 0

    set_inputs()

    def steps_only(n):
        t = clock["t"]
        for _ in range(n):
            do_step(c, t, STEP, 1)
            t += STEP
        clock["t"] = t

    def set_get(n):  # what a master adds around each doStep for this FMU
        for _ in range(n):
            set_inputs()
            get_real(c, vr_out, len(outputs), val_out)

    def set_get_fmpy(n):
        real_vrs, real_vals = [vr for vr, _ in real_in], [v for _, v in real_in]
        int_vrs, int_vals = [vr for vr, _ in int_in], [v for _, v in int_in]
        for _ in range(n):
            if real_vrs:
                slave.setReal(real_vrs, real_vals)
            if int_vrs:
                slave.setInteger(int_vrs, int_vals)
            slave.getReal(outputs)

    def empty_calls(n):
        for _ in range(n):
            get_real(c, no_vr, 0, no_val)

    # warm-up, then remember the state every doStep run starts from
    for _ in range(warmup):
        set_get(1)
        steps_only(1)
    state = slave.getFMUstate()
    start_time = clock["t"]
    set_state = slave._functions["fmi2SetFMUstate"]

    def steps_from_state(n):
        assert set_state(c, state) == 0  # one call, negligible against n steps
        clock["t"] = start_time
        steps_only(n)

    def empty_from_valid_outputs(n):
        get_real(c, no_vr, 0, no_val)  # outputs up to date: the empty call is a pure round trip
        empty_calls(n)

    kinds = {"doStep": steps_from_state, "set_get": set_get, "set_get_fmpy": set_get_fmpy,
             "empty": empty_from_valid_outputs}
    runs = {kind: [] for kind in kinds}
    gc.disable()
    try:
        for _ in range(repeats):  # interleaved, so that machine load drifts hit all kinds alike
            for kind, function in kinds.items():
                runs[kind] += timed(function, steps, 1)
    finally:
        gc.enable()
    slave.freeFMUstate(state)
    slave.terminate()
    slave.freeInstance()

    def median(kind):
        return statistics.median(runs[kind])

    return {
        "internal_step_s": internal_step,
        "sub_steps_per_doStep": max(1, -int(-STEP // internal_step)),
        "inputs": len(real_in) + len(int_in),
        "outputs": len(outputs),
        "doStep_us": median("doStep"),
        "doStep_us_min": min(runs["doStep"]),
        "set_get_us": median("set_get"),
        "set_get_fmpy_us": median("set_get_fmpy"),
        "step_with_set_get_us": median("doStep") + median("set_get"),
        "step_with_set_get_fmpy_us": median("doStep") + median("set_get_fmpy"),
        "empty_call_us": median("empty"),
        "runs_us": runs,
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fmu-dir", type=Path, default=ROOT / "fmus")
    parser.add_argument("--steps", type=int, default=2000, help="calls per timed run")
    parser.add_argument("--repeats", type=int, default=15, help="timed runs; the median is reported")
    parser.add_argument("--warmup", type=int, default=500, help="steps before timing")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        results = {name: bench_fmu(name, args.fmu_dir, Path(tmp), args.steps, args.repeats, args.warmup)
                   for name in ("Engine", "TorqueConverter", "Vehicle")}
    baseline = statistics.median(r["empty_call_us"] for r in results.values())
    report = {
        "command": "python " + " ".join(shlex.quote(a) for a in [sys.argv[0], *(argv or sys.argv[1:])]),
        "machine": machine(),
        "communication_step_s": STEP,
        "steps_per_run": args.steps,
        "repeats": args.repeats,
        "baseline_empty_ctypes_call_us": baseline,
        "fmus": results,
    }
    if args.json:
        print(json.dumps(report, indent=2))
        return 0
    m = report["machine"]
    print(f"machine: {m['cpu']}, {m.get('cores') or '?'} cores ({m['logical_cpus']} logical CPUs), "
          f"Python {m['python']}, fmpy {m['fmpy']}")
    print(f"doStep of {STEP * 1000:g} ms, median of {args.repeats} x {args.steps} calls (microseconds per call)")
    print(f"{'FMU':<16}{'sub-steps':>10}{'doStep':>9}{'(min)':>8}{'set+get':>10}{'set+get fmpy':>14}"
          f"{'step+io fmpy':>14}")
    for name, r in results.items():
        print(f"{name:<16}{r['sub_steps_per_doStep']:>10}{r['doStep_us']:>9.2f}{r['doStep_us_min']:>8.2f}"
              f"{r['set_get_us']:>10.2f}{r['set_get_fmpy_us']:>14.2f}{r['step_with_set_get_fmpy_us']:>14.2f}")
    print(f"baseline: empty ctypes round trip (fmi2GetReal of 0 variables) {baseline:.3f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
