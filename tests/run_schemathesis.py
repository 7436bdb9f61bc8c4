"""Run schemathesis, every check, over the schema a live designer server serves.

Bounded: a fixed number of examples per operation (and a time cap as a backstop), a loopback
server on a free port that is stopped at the end. Exit status: schemathesis's.
"""

import subprocess
import sys
from pathlib import Path

from inputshaping.web import running

EXAMPLES = 5
MAX_SECONDS = 90
# a robust design queued behind others takes seconds; the server's own wall budget is 60 s
REQUEST_TIMEOUT = 70


def main() -> int:
    config = Path(__file__).with_name("schemathesis.toml")
    with running() as url:
        return subprocess.call([
            sys.executable, "-m", "schemathesis.cli", "--config-file", str(config), "run",
            f"{url}/openapi.json", "--checks", "all", "--max-examples", str(EXAMPLES),
            "--max-time", str(MAX_SECONDS), "--workers", "2", "--seed", "1",
            "--request-timeout", str(REQUEST_TIMEOUT),
            # not "coverage": its generator (schemathesis 4.32.5) crashed inside CPython once in
            # CI ("AST constructor recursion depth mismatch" while building negative bodies for
            # /api/analyze), after all 7204 generated requests had passed; examples and
            # fuzzing send the same checks over valid and invalid data
            "--phases", "examples,fuzzing"])


if __name__ == "__main__":
    sys.exit(main())
