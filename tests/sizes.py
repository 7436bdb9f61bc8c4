"""How large the costliest tests run: `make test` a seeded part, `make test-full` all of it.

``make test-full`` sets ``ISH_TEST_FULL=1``. A test that runs a part under ``make test`` says
which part and why its assertion still means what it says there.
"""

import os

FULL = os.environ.get("ISH_TEST_FULL") == "1"
