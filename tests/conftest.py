"""Helpers shared by the test modules."""

import pytest
from hypothesis import settings

from inputshaping.cli import main

# properties, not timings: hypothesis's default 200 ms deadline per example fails on a busy
# machine without saying anything about the code (speed lives in benchmarks/)
settings.register_profile("inputshaping", deadline=None)
settings.load_profile("inputshaping")


@pytest.fixture
def run(capsys):
    """Run the ``inputshaping`` command in process; returns (exit code, stdout, stderr)."""

    def run_cli(*argv):
        code = main(list(argv))
        out, err = capsys.readouterr()
        return code, out, err

    return run_cli
