"""BackgroundWriter: a batch's folders written on one thread, in order, stopping at the first error."""

import threading
import time

import pytest

from regiongrasp_cli.grasps.background import BackgroundWriter


def test_writes_run_in_call_order_on_another_thread():
    done, threads = [], set()

    def write(i):
        time.sleep(0.01 * (i % 2))  # uneven work: the order must still hold
        done.append(i)
        threads.add(threading.get_ident())

    with BackgroundWriter(write) as writer:
        for i in range(6):
            writer(i)
    assert done == list(range(6))
    assert threads and threading.get_ident() not in threads


def test_a_failed_write_stops_the_batch_and_is_raised():
    done = []
    started = threading.Event()

    def write(i):
        if i == 1:
            started.set()
            raise ValueError("disk full")
        done.append(i)

    with pytest.raises(ValueError, match="disk full"):
        with BackgroundWriter(write) as writer:
            writer(0)
            writer(1)
            started.wait(5)
            time.sleep(0.05)  # the failure has happened: the next call raises it
            writer(2)
            writer(3)
    assert done == [0]


def test_an_error_while_sampling_drops_the_writes_not_started():
    done, gate = [], threading.Event()

    def write(i):
        gate.wait(5)
        done.append(i)

    with pytest.raises(KeyboardInterrupt):
        with BackgroundWriter(write) as writer:
            writer(0)
            writer(1)
            writer(2)
            time.sleep(0.05)  # 0 has started and waits on the gate until after the interrupt
            threading.Timer(0.2, gate.set).start()
            raise KeyboardInterrupt
    assert done == [0]  # the write in progress finished; the queued ones never ran
