"""The benchmark's one child-process runner: the answer, or what went wrong, and the kill."""

import math
import os
import time

import pytest

from mol_drum.verification.bench.measure import in_child


@pytest.mark.parametrize("fresh", [False, pytest.param(True, marks=pytest.mark.slow)])
def test_the_answer_comes_from_a_child(fresh):
    assert in_child(os.getppid, (), timeout_s=60, fresh=fresh) == (os.getpid(), "")


def test_an_exception_in_the_child_is_reported():
    value, failure = in_child(math.sqrt, (-1.0,), timeout_s=60)
    assert value is None and failure == "error: ValueError: math domain error"


def test_a_child_that_dies_is_reported_with_its_exit_code():
    assert in_child(os._exit, (3,), timeout_s=60) == (None, "crashed (exit code 3)")


def test_a_child_over_its_budget_is_killed():
    t0 = time.perf_counter()
    assert in_child(time.sleep, (120,), timeout_s=1) == (None, "timeout after 1 s")
    assert time.perf_counter() - t0 < 60          # killed, not waited for
