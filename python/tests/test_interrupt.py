"""Ctrl-C during a long synth, compare or responses raises KeyboardInterrupt within a second.

In process: a timer thread sends SIGINT to this process 0.5 s into a call that would
take many seconds; the call must raise KeyboardInterrupt less than 1 s after the
signal. And once from a child process, as a user at a terminal would see it."""

import os
import signal
import subprocess
import sys
import threading
import time

import pytest

import flexcrank
from conftest import PAPER_LENGTHS, PAPER_RIG, REDUCED, ROOT

DELAY = 0.5


@pytest.fixture(autouse=True)
def python_default_sigint():
    # Python turns SIGINT into KeyboardInterrupt only when the process started with the
    # signal's default action; a process started in the background by a non-interactive
    # shell (nohup ... &, some CI runners) inherits SIGINT ignored. These tests are about
    # what a user at a terminal sees: Python's own handler, installed here.
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


def interrupted_within_a_second(call):
    sent = []

    def fire():
        sent.append(time.perf_counter())
        os.kill(os.getpid(), signal.SIGINT)

    timer = threading.Timer(DELAY, fire)
    start = time.perf_counter()
    timer.start()
    try:
        call()
    except KeyboardInterrupt:
        raised = time.perf_counter()
    else:
        # The call ended before the signal: never let the signal reach pytest.
        timer.cancel()
        if sent:
            try:
                time.sleep(1.0)
            except KeyboardInterrupt:
                pass
        pytest.fail(f"the call ended after {time.perf_counter() - start:.2f} s, before the signal")
    finally:
        timer.cancel()
        timer.join()
    assert sent, "the timer did not fire"
    elapsed = raised - sent[0]
    assert 0.0 <= elapsed < 1.0, elapsed
    return elapsed


def test_keyboard_interrupt_during_synth_within_a_second():
    # Differential evolution with a budget of 10^6 simulations: minutes of work.
    interrupted_within_a_second(
        lambda: flexcrank.synth(PAPER_LENGTHS, method="de", budget=1_000_000))


def test_keyboard_interrupt_during_synth_with_progress_and_threads():
    seen = []
    interrupted_within_a_second(
        lambda: flexcrank.synth(PAPER_LENGTHS, method="nelder-mead", budget=1_000_000,
                                threads=1, progress=seen.append))
    assert seen


def test_keyboard_interrupt_during_compare_within_a_second():
    interrupted_within_a_second(lambda: flexcrank.compare(REDUCED, budget=5000, seeds=20))


def test_keyboard_interrupt_during_responses_within_a_second():
    # 20,000 paper-rig designs over 1 s each (201 samples, 25 Numerov steps per sample:
    # h omega_max = 1.75, within the stability limit, so every design is simulated, not
    # refused by its health check) in one parallel pass: about 6 s of work on 2 cores.
    import numpy as np
    n = 20_000
    designs = {"crank.length": np.linspace(0.045, 0.055, n),
               "rod.length": np.linspace(0.345, 0.355, n)}
    longer = {"simulation.t_end": 1.0, "simulation.samples": 201, "simulation.substeps": 25}
    interrupted_within_a_second(
        lambda: flexcrank.responses(str(PAPER_RIG), designs, set=longer))


def test_work_after_an_interrupt_is_unchanged():
    # The stop flag is per call: a call after an interrupted one runs in full.
    args = dict(methods="random", budget=20, seeds=1)
    assert flexcrank.compare(PAPER_LENGTHS, **args)["evaluations"].tolist() == [20, 20]


CHILD = f"""
import signal, sys, time, flexcrank
signal.signal(signal.SIGINT, signal.default_int_handler)  # as at a terminal (see above)
print("started", flush=True)
t = time.perf_counter()
try:
    flexcrank.{{call}}
except KeyboardInterrupt:
    print("interrupted", flush=True)
    sys.exit(3)
print("finished", time.perf_counter() - t, flush=True)
"""


@pytest.mark.parametrize("call", [
    f"compare({str(REDUCED)!r}, budget=5000, seeds=20)",
    f"synth({str(PAPER_LENGTHS)!r}, method='de', budget=1_000_000)",
], ids=["compare", "synth"])
def test_keyboard_interrupt_in_a_child_process(call):
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD.replace("{call}", call)], cwd=ROOT,
        stdout=subprocess.PIPE, text=True
    )
    assert child.stdout.readline().strip() == "started"
    time.sleep(1.0)
    sent = time.perf_counter()
    child.send_signal(signal.SIGINT)
    out, _ = child.communicate(timeout=30)
    elapsed = time.perf_counter() - sent
    assert child.returncode == 3, out
    assert "interrupted" in out
    assert elapsed < 1.0, elapsed
