"""Start-up time of the command line: ``inputshaping --help``, ``design zv``, ``design ei``.

Each command runs as a fresh process (the cost a user pays per call), timed as the median and
the best of several runs, next to the baseline of the same interpreter starting and exiting
(``python -c pass``) timed in the same run; the ratio is to that baseline. Targets of issue 15
on this 2-core machine: ``--help`` under 0.3 s and ``design zv`` under 0.6 s. The last rows say
which heavy modules each command imports (``python -X importtime``): none of scipy,
matplotlib or the crane for ``--help`` and ``design zv``.
"""

import statistics
import subprocess
import sys
import time

RUNS = 7
COMMANDS = {
    "--help": ["--help"],
    "design zv": ["design", "zv", "--frequency", "4"],
    "design ei (scipy's solver)": ["design", "ei", "--frequency", "4", "--humps", "2"],
}
TARGETS = {"--help": 0.3, "design zv": 0.6}
HEAVY = ("scipy", "matplotlib", "inputshaping.crane", "inputshaping.iir")


def seconds(argv):
    times = []
    for _ in range(RUNS):
        t0 = time.perf_counter()
        subprocess.run(argv, check=True, capture_output=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), min(times)


def heavy_imports(args):
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "inputshaping.cli", *args],
                          capture_output=True, text=True, check=True)
    names = {ln.split("|")[-1].strip() for ln in proc.stderr.splitlines() if "|" in ln}
    return sorted({h for h in HEAVY if any(n == h or n.startswith(h + ".") for n in names)})


def main():
    base, base_best = seconds([sys.executable, "-c", "pass"])
    print(f"baseline python -c pass: median {base:.3f} s (best {base_best:.3f} s)")
    print(f"{'command':<28} {'median [s]':>10} {'best [s]':>9} {'x baseline':>10}  target")
    for name, args in COMMANDS.items():
        med, best = seconds([sys.executable, "-m", "inputshaping.cli", *args])
        target = TARGETS.get(name)
        verdict = "" if target is None else f"< {target:g} s: {'met' if med < target else 'MISSED'}"
        print(f"{name:<28} {med:>10.3f} {best:>9.3f} {med / base:>10.1f}  {verdict}")
    for name, args in COMMANDS.items():
        print(f"heavy modules imported by {name}: {', '.join(heavy_imports(args)) or 'none'}")


if __name__ == "__main__":
    main()
