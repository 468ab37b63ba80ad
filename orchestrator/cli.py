"""The ``driveline`` command: run a cycle, export the FMUs, benchmark, print the shift chart."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from orchestrator.analysis.metrics import format_table
from orchestrator.cycles import CycleError, list_cycles
from orchestrator.fmi import FmuArchiveError, FmuError
from orchestrator.master import SimulationError
from orchestrator.schedules import ScheduleError
from orchestrator.system import SystemDescriptionError
from orchestrator.vehicles import VehicleSpecError

#: errors that are the user's to fix: reported in one line, no traceback
USER_ERRORS = (CycleError, ScheduleError, VehicleSpecError, SystemDescriptionError, FmuError,
               FmuArchiveError, FileNotFoundError, ValueError)


def _parse_fmu_overrides(items: list[str]) -> dict[str, str]:
    overrides = {}
    for item in items:
        name, sep, path = item.partition("=")
        if not sep or not name or not path:
            raise ValueError(f"--fmu expects COMPONENT=PATH (e.g. engine=my/Engine.fmu), got {item!r}")
        overrides[name] = path
    return overrides


def command_run(args: argparse.Namespace) -> int:
    from orchestrator.results import plot_drive_cycle
    from orchestrator.run import RunConfig, run_cycle

    config = RunConfig(vehicle=args.vehicle, cycle=args.cycle, schedule=args.schedule, step_size=args.step,
                       algorithm=args.algorithm, fmus=_parse_fmu_overrides(args.fmu))
    out_dir = Path(args.out)
    try:
        output = run_cycle(config)
    except SimulationError as error:
        out_dir.mkdir(parents=True, exist_ok=True)
        path = error.partial_result.write_csv(out_dir / "result.csv")
        raise SimulationError(f"{error} (the result up to then is in {path}, marked incomplete)",
                              error.component, error.time, error.partial_result) from None
    out_dir.mkdir(parents=True, exist_ok=True)
    result = output.result
    for name in ("result.csv", "result.parquet", "result.mat"):
        result.write(out_dir / name)
    metrics = {**output.metrics.to_dict(), "wall_time_s": result.metadata["wall_time_s"]}
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    plots = [] if args.no_plots else plot_drive_cycle(result, out_dir)
    print(f"{config.vehicle} car on {config.cycle}, schedule {config.schedule}, macro step {config.step_size} s")
    print(format_table(output.metrics))
    print(f"wall time {metrics['wall_time_s']:.2f} s; results in {out_dir}/ "
          f"(result.csv, result.parquet, result.mat, metrics.json{', plots' if plots else ''})")
    return 0


def command_export(args: argparse.Namespace) -> int:
    from orchestrator.export import export_fmus

    for path in export_fmus(Path(args.out)):
        print(f"wrote {path}")
    return 0


def command_bench(args: argparse.Namespace) -> int:
    from orchestrator.bench import benchmark
    from orchestrator.run import RunConfig

    figures = benchmark(RunConfig(cycle=args.cycle), repeats=args.repeats)
    if args.json:
        print(json.dumps(figures, indent=2))
    else:
        print(f"{figures['cycle']}: {figures['macro_steps']} macro steps of 10 ms, best of {args.repeats}")
        print(f"  orchestrator        {figures['orchestrator_us_per_step']:8.1f} us per macro step")
        print(f"  hand-written fmpy   {figures['baseline_us_per_step']:8.1f} us per macro step")
        print(f"  ratio               {figures['ratio']:8.3f}")
    return 0


def command_chart(args: argparse.Namespace) -> int:
    from orchestrator.control import ShiftController
    from orchestrator.schedules import load_schedule

    print(ShiftController(load_schedule(args.schedule)).mermaid())
    return 0


def parser() -> argparse.ArgumentParser:
    main = argparse.ArgumentParser(prog="driveline", description=__doc__)
    commands = main.add_subparsers(dest="command", required=True)

    run = commands.add_parser("run", help="drive a cycle with the car in co-simulation")
    run.add_argument("--cycle", default="ECE-15", help=f"cycle name ({', '.join(list_cycles())}) or CSV file "
                     "with columns time_s,speed_kmh")
    run.add_argument("--vehicle", default="paper", help="vehicle name or TOML file")
    run.add_argument("--schedule", default="default", help="shift schedule name or TOML file")
    run.add_argument("--step", type=float, default=0.01, help="macro step (s)")
    run.add_argument("--algorithm", choices=("gauss-seidel", "jacobi"), default="gauss-seidel")
    run.add_argument("--fmu", action="append", default=[], metavar="COMPONENT=PATH",
                     help="replace a plant FMU (engine, converter, vehicle)")
    run.add_argument("--out", default="out", help="folder for results and plots")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    run.set_defaults(handler=command_run)

    export = commands.add_parser("export", help="export the Modelica plant to FMUs")
    export.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "fmus"),
                        help="folder for the FMUs (default: the project's fmus/)")
    export.set_defaults(handler=command_export)

    bench = commands.add_parser("bench", help="time the orchestrator against a hand-written fmpy loop")
    bench.add_argument("--cycle", default="ECE-15")
    bench.add_argument("--repeats", type=int, default=3)
    bench.add_argument("--json", action="store_true", help="print the figures as JSON")
    bench.set_defaults(handler=command_bench)

    chart = commands.add_parser("chart", help="print the shift controller's state machine (Mermaid)")
    chart.add_argument("--schedule", default="default")
    chart.set_defaults(handler=command_chart)
    return main


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.handler(args)
    except (SimulationError, *USER_ERRORS) as error:
        print(f"driveline {args.command}: error: {error}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
