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
# of its own; one per pytest worker would put four on two cores), the headless browser, and each
# reproduction (run once, by the worker that runs the tests looking at it).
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
    config.addinivalue_line("markers", "reproduction(name): the test looks at the session's one "
                                       "run of reproduction `name` (fixture `reproduction`)")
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
    """Put the tests of a shared resource in one xdist group; the long groups go first.

    A group runs on one worker from start to end: started last, the browser's minutes or a
    reproduction would leave the other worker idle at the end of the run.
    """
    groups = {}
    for item in items:
        paper = item.get_closest_marker("reproduction")
        group = "cluster" if "cluster" in getattr(item, "fixturenames", ()) else \
            f"reproduction-{paper.args[0]}" if paper is not None else _GROUPS.get(item.path.name)
        if group is not None:
            item.add_marker(pytest.mark.xdist_group(group))
            groups[item.nodeid] = group
    items.sort(key=lambda item: groups.get(item.nodeid) in (None, "cluster"))


@pytest.fixture
def run(capsys):
    """Run the ``inputshaping`` command in process; returns (exit code, stdout, stderr)."""

    def run_cli(*argv):
        code = main(list(argv))
        out, err = capsys.readouterr()
        return code, out, err

    return run_cli


_CLUSTER = []
_QUIET_DASK = {"distributed.worker.profile.enabled": False,
               "distributed.admin.system-monitor.interval": "5s",
               "distributed.admin.tick.interval": "1s",
               "distributed.worker.memory.monitor-interval": "1s"}


@pytest.fixture
def cluster():
    """A 2-worker Dask LocalCluster and its client, shared by the tests of every module.

    Started by the first test that asks, closed after the last of a run of such tests (one run
    under xdist: they form one group): idle, the cluster costs about 5 s of CPU a minute.
    """
    if not _CLUSTER:
        import dask
        from distributed import Client, LocalCluster

        # the monitors sample every 10-500 ms: idle, the cluster spent ~9 s of CPU a minute
        # (scheduler, nannies and workers); at these intervals ~1 s. Nothing here reads them.
        dask.config.set(_QUIET_DASK)
        # two single-thread worker processes: processes, so that a worker can be killed
        lc = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          dashboard_address=":0")
        _CLUSTER.extend([lc, Client(lc)])
    return tuple(_CLUSTER)


@pytest.hookimpl(trylast=True)
def pytest_runtest_teardown(item, nextitem):
    """Close the cluster when the next test does not use it (after the test's own teardown)."""
    if _CLUSTER and "cluster" not in getattr(nextitem, "fixturenames", ()):
        lc, client = _CLUSTER
        _CLUSTER.clear()
        client.close()
        lc.close()


@pytest.fixture(scope="session")
def _reproductions():
    return {}


@pytest.fixture
def reproduction(request, _reproductions, tmp_path_factory):
    """The session's one run of the reproduction named by the test's ``reproduction`` mark."""
    import reproductions

    name = request.node.get_closest_marker("reproduction").args[0]
    if name not in _reproductions:
        try:
            _reproductions[name] = reproductions.run(name, tmp_path_factory.mktemp(name))
        except Exception as exc:  # every test of the paper fails with it, the run is not redone
            _reproductions[name] = exc
    got = _reproductions[name]
    if isinstance(got, Exception):
        raise got
    return got
