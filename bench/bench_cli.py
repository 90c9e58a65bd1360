"""How long the CLI takes to start (issue 12, item 17), printed, not
asserted: the median wall time of `moonloop --help`, `moonloop run --help`
and `moonloop analyze --help` (which imports scipy and python-control) in
fresh interpreters. The target for the first two is under 0.5 s.

Run: .venv/bin/python bench/bench_cli.py [--repeat 7]
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

COMMANDS = (["--help"], ["run", "--help"], ["replay", "--help"], ["montecarlo", "--help"],
            ["analyze", "--help"])


def wall_s(argv: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "moonloop", *argv], check=True,
                   stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    for argv in COMMANDS:
        times = [wall_s(argv) for _ in range(args.repeat)]
        print(f"moonloop {' '.join(argv):16} median {statistics.median(times):.3f} s, "
              f"min {min(times):.3f} s ({args.repeat} runs)")


if __name__ == "__main__":
    main()
