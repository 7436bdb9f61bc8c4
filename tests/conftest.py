"""Helpers shared by the test modules."""

import pytest

from inputshaping.cli import main


@pytest.fixture
def run(capsys):
    """Run the ``inputshaping`` command in process; returns (exit code, stdout, stderr)."""

    def run_cli(*argv):
        code = main(list(argv))
        out, err = capsys.readouterr()
        return code, out, err

    return run_cli
