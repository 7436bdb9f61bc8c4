"""Write the headers that ``make test-c-header`` compiles, by the CLI's verbs in one interpreter.

Usage: ``python tests/c_headers.py OUT``. Each line runs as ``inputshaping <line>`` does; an
interpreter per line repeated ~2 s of imports each (14 of the step's 18 s of CPU). The
section header ``so.h`` comes from :func:`inputshaping.export.c_header`. Exit status: the first
failing line's (its one-line error on stderr), else 0.
"""

import shlex
import sys
from pathlib import Path

import inputshaping as ish
from inputshaping import export
from inputshaping.cli import main as cli

LINES = [
    "design cv --frequency 4 --damping 0.03 --humps 3 -o {out}/cv.json",
    "export {out}/cv.json --format c-header --fs 1000 --name dg -o {out}/dg.h",
    "schedule --variable-range 0.4 1.0 --pendulum --design zvd --cells 4 -o {out}/tb.json",
    "export {out}/tb.json --format c-header --fs 100 --name tb -o {out}/tb.h",
    "schedule --variable-range 0.4 1.0 --pendulum --design cheby2 --cells 3 --fs 100 "
    "-o {out}/ti.json",
    "export {out}/ti.json --format c-header --name ti -o {out}/ti.h",
]


def main(out: str) -> int:
    for line in LINES:
        code = cli(shlex.split(line.format(out=shlex.quote(out))))
        if code:
            return code
    sos = ish.cheby2_bandstop(4, 20.0, (0.38, 4.2), fs=100.0)
    (Path(out) / "so.h").write_text(export.c_header(sos, name="so"), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1]))
