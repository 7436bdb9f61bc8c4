"""Start-up time of the command line: ``inputshaping --help``, ``design zv``, ``design ei``.

Each command runs as a fresh process (the cost a user pays per call) through the installed
``inputshaping`` script (``python -m inputshaping.cli`` when there is none), several times; each
row keeps its best CPU time (user + system of the child: on a shared machine the wall clock
also counts the other processes' turns) and its best wall time. Baselines timed in the same
run: the interpreter starting and exiting (``python -c pass``) and ``python -c "import numpy"``,
the floor of every command that computes. The children run with bytecode caching on (as an
installed package has its ``.pyc`` files), whatever ``PYTHONDONTWRITEBYTECODE`` says here.

Targets (issue 21): ``--help`` under 0.1 s and ``design zv`` under 0.3 s, read on the wall
clock of an idle machine; on a loaded one the CPU column is the cost. The last rows say which
heavy modules each command imports (``python -X importtime``): ``--help`` imports no numpy,
none of the three imports matplotlib or the crane, ``design zv`` no scipy.
"""

import os
import resource
import shutil
import subprocess
import sys
import time

RUNS = 9
COMMANDS = {
    "--help": ["--help"],
    "design zv": ["design", "zv", "--frequency", "4"],
    "design ei (scipy's solver)": ["design", "ei", "--frequency", "4", "--humps", "2"],
}
TARGETS = {"--help": 0.1, "design zv": 0.3}
HEAVY = ("numpy", "scipy", "matplotlib", "inputshaping.crane", "inputshaping.iir")
ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def command() -> list[str]:
    """The installed script beside this interpreter, else ``python -m inputshaping.cli``."""
    script = shutil.which("inputshaping", path=os.path.dirname(sys.executable))
    return [script] if script else [sys.executable, "-m", "inputshaping.cli"]


def seconds(argv: list[str]) -> tuple[float, float]:
    """Best CPU time (user + system) and best wall time of `argv` over RUNS runs, after one."""
    subprocess.run(argv, check=True, capture_output=True, env=ENV)  # writes the .pyc files
    cpu, wall = [], []
    for _ in range(RUNS):
        r0, t0 = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
        subprocess.run(argv, check=True, capture_output=True, env=ENV)
        wall.append(time.perf_counter() - t0)
        r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    return min(cpu), min(wall)


def heavy_imports(args: list[str]) -> list[str]:
    proc = subprocess.run([sys.executable, "-X", "importtime", "-m", "inputshaping.cli", *args],
                          capture_output=True, text=True, check=True, env=ENV)
    names = {ln.split("|")[-1].strip() for ln in proc.stderr.splitlines() if "|" in ln}
    return sorted({h for h in HEAVY if any(n == h or n.startswith(h + ".") for n in names)})


def main() -> None:
    print(f"load average: {' '.join(f'{v:.1f}' for v in os.getloadavg())} "
          f"({os.cpu_count()} CPUs); the targets are read on an idle machine's wall clock")
    base = seconds([sys.executable, "-c", "pass"])
    numpy = seconds([sys.executable, "-c", "import numpy"])
    row = "{:<28} {:>8.3f} {:>9.3f} {:>8.2f}  {}"
    print(f"{'command':<28} {'CPU [s]':>8} {'wall [s]':>9} {'x numpy':>8}  target")
    print(row.format("python -c pass", *base, base[0] / numpy[0], ""))
    print(row.format('python -c "import numpy"', *numpy, 1.0, ""))
    cli = command()
    for name, args in COMMANDS.items():
        cpu, wall = seconds([*cli, *args])
        target = TARGETS.get(name)
        verdict = "" if target is None else (
            f"< {target:g} s: CPU {'met' if cpu < target else 'MISSED'}, "
            f"wall {'met' if wall < target else 'MISSED'}")
        print(row.format(name, cpu, wall, cpu / numpy[0], verdict))
    for name, args in COMMANDS.items():
        print(f"heavy modules imported by {name}: {', '.join(heavy_imports(args)) or 'none'}")


if __name__ == "__main__":
    main()
