"""Run schemathesis, every check, over the schema a live designer server serves.

Bounded by cases, not by time: EXAMPLES per operation and phase, seeded (387 requests over the
6 operations, 2026-12-21; FULL_EXAMPLES under ``make test-full``), so a busy machine makes the
run slower, never smaller (with ``--max-time`` schemathesis keeps drawing cases until the time
is spent). A loopback server on a free port, stopped at the end; a run still going after
TIMEOUT seconds is stopped and fails. Exit status: schemathesis's.
"""

import os
import subprocess
import sys
from pathlib import Path

from inputshaping.web import running

EXAMPLES = 100
FULL_EXAMPLES = 400
TIMEOUT = 900
# a robust design queued behind others takes seconds; the server's own wall budget is 60 s
REQUEST_TIMEOUT = 70


def main() -> int:
    config = Path(__file__).with_name("schemathesis.toml")
    examples = FULL_EXAMPLES if os.environ.get("ISH_TEST_FULL") == "1" else EXAMPLES
    with running() as url:
        try:
            return subprocess.call([
                sys.executable, "-m", "schemathesis.cli", "--config-file", str(config), "run",
                f"{url}/openapi.json", "--checks", "all", "--max-examples", str(examples),
                "--workers", "2", "--seed", "1", "--request-timeout", str(REQUEST_TIMEOUT),
                # not "coverage": its generator (schemathesis 4.32.5) crashed inside CPython once
                # in CI ("AST constructor recursion depth mismatch" while building negative
                # bodies for /api/analyze), after all 7204 generated requests had passed;
                # examples and fuzzing send the same checks over valid and invalid data
                "--phases", "examples,fuzzing"], timeout=TIMEOUT)
        except subprocess.TimeoutExpired:
            print(f"schemathesis stopped: still running after {TIMEOUT} s", file=sys.stderr)
            return 1


if __name__ == "__main__":
    sys.exit(main())
