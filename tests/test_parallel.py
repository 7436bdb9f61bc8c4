"""The executor= convention's home (inputshaping.parallel) and its old path."""

import inputshaping as ish
from inputshaping import parallel
from inputshaping.study import executor


def test_old_path_reexports_the_same_objects():
    for name in executor.__all__:
        assert getattr(executor, name) is getattr(parallel, name), name
    assert ish.map_chunks is parallel.map_chunks


def test_chunks_in_index_order_whatever_the_chunk():
    for chunk in (1, 3, 10):
        parts = parallel.map_chunks(lambda a, b: list(range(a, b)), 10, chunk=chunk)
        assert [i for part in parts for i in part] == list(range(10))


def test_worker_count_of_each_executor():
    import concurrent.futures as cf

    assert parallel.worker_count() == 1
    assert parallel.worker_count(workers=3) == 3
    with cf.ThreadPoolExecutor(5) as pool:
        assert parallel.worker_count(pool) == 5


def test_progress_counts_what_each_chunk_says():
    calls = []
    parallel.map_chunks(divmod, 10, chunk=4, progress=lambda d, t: calls.append((d, t)),
                        count=lambda a, b: b - a)
    assert calls == [(4, 10), (8, 10), (10, 10)]


def test_study_tasks_are_whole_chunks_about_four_per_worker():
    from inputshaping.study.montecarlo import task_size

    assert task_size("crane", 50, 600) == 150             # 12 chunks, 4 tasks here
    assert task_size("crane", 50, 600, workers=2) == 100  # 8 tasks on two workers
    assert task_size("crane", 50, 120, workers=8) == 50   # never less than a chunk
    assert task_size("mode", 4096, 2**21, workers=2) == 2**18
    assert task_size("mode", 4096, 2**18, workers=8) == 2**17   # at least 32 blocks
    assert task_size("mode", 4096, 9001) == 9001          # at most the study
    assert task_size("crane", 512, 10**6) == 8192         # at most 16 chunks of 512
    assert task_size("mode", 65536, 2 * 10**7) == 2**20   # at most 256 blocks
    assert task_size("crane", 10_000, 10**6) == 10_000    # but never less than a chunk
    calls = []
    ish.monte_carlo(ish.zv(4.0), plant={"frequency": ("uniform", 3.0, 5.0)}, n=4096 * 40,
                    seed=0, chunk=4096, progress=lambda d, t: calls.append((d, t)))
    assert calls == [(32, 40), (40, 40)]


def _fail_first_else_sleep(start, stop):
    import time

    if start == 0:
        raise ValueError("chunk 0 failed")
    time.sleep(60)


def test_a_failed_chunk_stops_a_pool_of_its_own_at_once():
    # the other chunks sleep a minute: waiting for the ones the workers already took would
    # take that long; the workers are stopped instead (a Ctrl-C is handled the same way)
    import time

    import pytest

    t = time.perf_counter()
    with pytest.raises(ValueError, match="chunk 0 failed"):
        parallel.map_chunks(_fail_first_else_sleep, 6, chunk=1, workers=2)
    assert time.perf_counter() - t < 30
