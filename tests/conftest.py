"""Helpers shared by the test modules."""

import pytest
import scipy.linalg  # noqa: F401  (loads numpy's and scipy's BLAS, for the controller to find)
from hypothesis import settings
from threadpoolctl import ThreadpoolController

from inputshaping.cli import main

# properties, not timings: hypothesis's default 200 ms deadline per example fails on a busy
# machine without saying anything about the code (speed lives in benchmarks/)
settings.register_profile("inputshaping", deadline=None)
settings.load_profile("inputshaping")

# `make test-python` runs pytest on both cores (pytest-xdist, --dist loadgroup). Tests that share
# a heavy resource run on one worker, one after another: the Dask cluster (two worker processes
# of its own; one per pytest worker would put four on two cores) and the headless browser.
_GROUPS = {"test_web_browser.py": "browser"}


# One BLAS thread per pytest process: two workers already fill the two cores, and OpenBLAS's
# extra threads spin against the other processes (an SVD of 750 x 750 at load 17: 7.5 s of CPU
# on two threads, 0.7 s on one). Tests marked blas_threads run with every thread.
_BLAS = ThreadpoolController()
_BLAS_THREADS = max((lib["num_threads"] for lib in _BLAS.info() if lib["user_api"] == "blas"),
                    default=1)


def pytest_configure(config):
    """BLAS on one thread for the whole run."""
    config.addinivalue_line("markers", "blas_threads: run with every BLAS thread (the rest of "
                                       "the suite runs on one per pytest process)")
    _BLAS.limit(limits=1, user_api="blas")


@pytest.fixture(autouse=True)
def _blas_threads(request):
    """Every BLAS thread for a test marked blas_threads, one for the others."""
    if request.node.get_closest_marker("blas_threads") is None:
        yield
        return
    with _BLAS.limit(limits=_BLAS_THREADS, user_api="blas"):
        yield


def pytest_collection_modifyitems(items):
    """Put the tests of a shared resource in one xdist group."""
    for item in items:
        group = "cluster" if "cluster" in getattr(item, "fixturenames", ()) else \
            _GROUPS.get(item.path.name)
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))


@pytest.fixture
def run(capsys):
    """Run the ``inputshaping`` command in process; returns (exit code, stdout, stderr)."""

    def run_cli(*argv):
        code = main(list(argv))
        out, err = capsys.readouterr()
        return code, out, err

    return run_cli


@pytest.fixture(scope="session")
def cluster():
    """A 2-worker Dask LocalCluster and its client, shared by the tests of every module."""
    from distributed import Client, LocalCluster

    # two single-thread worker processes: processes, so that a worker can be killed
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as lc, Client(lc) as client:
        yield lc, client
