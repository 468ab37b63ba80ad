"""Cost of containment: a closed-loop run in a child process against the same run in this one.

Both drive the paper's car over the cycle with the stock FMUs, the same ``run_cycle`` call; the
contained one forks a child that records into memory-mapped files and sends the ``RunOutput``
back (orchestrator/contained.py); and an empty child (``run_contained(int)``), the fork, pipe and join
alone. Alternating, best of ``--repeats`` each; the spread of the in-process runs says how much
the machine itself varies. Run from the project
root::

    python benchmarks/containment.py [--cycle ECE-15] [--repeats 5] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time

from orchestrator.config import RunConfig
from orchestrator.contained import run_contained
from orchestrator.run import run_cycle


def timed(call) -> float:
    started = time.perf_counter()
    call()
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cycle", default="ECE-15")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    config = RunConfig(cycle=args.cycle)
    run_cycle(config)  # warm-up: imports, page cache
    direct, contained, empty = [], [], []
    for _ in range(args.repeats):
        direct.append(timed(lambda: run_cycle(config)))
        contained.append(timed(lambda: run_contained(run_cycle, config)))
        empty.append(timed(lambda: run_contained(int)))  # the fork, the pipe and the join alone
    figures = {"cycle": args.cycle, "repeats": args.repeats, "direct_s": min(direct), "contained_s": min(contained),
               "overhead_pct": (min(contained) / min(direct) - 1) * 100, "empty_child_s": min(empty),
               "spread_direct_pct": (max(direct) / min(direct) - 1) * 100,
               "machine": f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores"}
    if args.json:
        print(json.dumps(figures, indent=2))
        return
    print(f"{args.cycle}, best of {args.repeats}: in process {figures['direct_s']:.3f} s, contained "
          f"{figures['contained_s']:.3f} s, overhead {figures['overhead_pct']:+.1f} %; an empty child "
          f"{figures['empty_child_s'] * 1000:.0f} ms; the in-process runs spread by {figures['spread_direct_pct']:.0f} %")


if __name__ == "__main__":
    main()
