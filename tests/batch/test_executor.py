"""map_ordered: ordered answers, failures as records, lost workers retried."""

import concurrent.futures as cf
import os

import pytest

from mol_drum.batch import BatchError, map_ordered, map_values


def _square(x):
    if x == 3:
        raise ValueError("three is not allowed")
    return x * x


def _die_once(item):
    """Kill the worker process the first time item 2 is run (a marker file remembers)."""
    x, marker = item
    if x == 2 and not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(1)
    return x + 100


def test_serial_order_and_failure_record():
    got = map_ordered(_square, range(5))
    assert [o.value for o in got] == [0, 1, 4, None, 16]
    assert got[3].error.type == "ValueError" and "three" in got[3].error.message
    with pytest.raises(BatchError, match="task 3 failed: ValueError: three"):
        map_values(_square, range(5))
    assert map_values(_square, [5, 6]) == [25, 36]


def test_process_pool_failure_does_not_abort_the_others():
    seen = []
    with cf.ProcessPoolExecutor(2) as pool:
        got = map_ordered(_square, range(6), pool, on_result=lambda i, o: seen.append(i))
    assert [o.value for o in got] == [0, 1, 4, None, 16, 25]
    assert got[3].error.type == "ValueError"
    assert sorted(seen) == list(range(6))


def test_lost_worker_is_retried_on_a_fresh_pool(tmp_path):
    items = [(x, str(tmp_path / "died")) for x in range(6)]
    with cf.ProcessPoolExecutor(2) as pool:
        got = map_ordered(_die_once, items, pool)
    assert (tmp_path / "died").exists()                  # a worker really died
    assert [o.value for o in got] == [100 + x for x in range(6)]


def test_lost_worker_without_retry_is_recorded(tmp_path):
    items = [(x, str(tmp_path / "died")) for x in range(4)]
    with cf.ProcessPoolExecutor(2) as pool:
        got = map_ordered(_die_once, items, pool, retry_lost=0)
    assert got[2].error.type == "BrokenProcessPool"


_INIT_MARK = "MOL_DRUM_TEST_INIT"


def _mark_init():
    os.environ[_INIT_MARK] = "1"


def _was_initialised(item):
    x, marker = item
    if x == 2 and not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(1)
    return os.environ.get(_INIT_MARK) == "1"


def test_a_fresh_pool_after_a_lost_worker_keeps_the_pools_initializer(tmp_path):
    """The replacement pool is configured as the one it replaces (open_executor's workers
    tune their allocator in the initializer)."""
    items = [(x, str(tmp_path / "died")) for x in range(6)]
    with cf.ProcessPoolExecutor(2, initializer=_mark_init) as pool:
        got = map_ordered(_was_initialised, items, pool)
    assert (tmp_path / "died").exists()
    assert [o.value for o in got] == [True] * 6


def test_mol_drums_own_processes_tune_their_allocator(monkeypatch):
    from mol_drum import __main__ as front_door
    from mol_drum.batch import malloc, open_executor, tune_malloc

    with open_executor(workers=2) as pool:
        assert pool._initializer is tune_malloc
    calls = []
    monkeypatch.setattr(malloc, "tune_malloc", lambda: calls.append(1) or True)
    with pytest.raises(SystemExit):
        front_door.main(["--help"])
    assert calls == [1]
