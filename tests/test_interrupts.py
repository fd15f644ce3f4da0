"""Ctrl-C and SIGTERM: one exception with the shell's exit code, delivered until it is handled."""
import gc
import os
import signal
import time

import pytest

from epuck_sim.interrupts import Interrupted, StopSignals


@pytest.mark.parametrize("signum, code", [(signal.SIGINT, 130), (signal.SIGTERM, 143)])
def test_a_signal_raises_interrupted_with_the_shell_exit_code(signum, code):
    with StopSignals() as stop:
        with pytest.raises(KeyboardInterrupt) as info:      # cleanup written for Ctrl-C runs too
            os.kill(os.getpid(), signum)
            time.sleep(5)
        stop.caught()
    assert isinstance(info.value, Interrupted)
    assert info.value.exit_code == code and info.value.name == signal.Signals(signum).name


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")   # the swallowed raise
def test_a_signal_swallowed_by_a_finaliser_is_delivered_again():
    """Python only prints an exception raised in __del__ (as in pymunk's GC callbacks during
    PPO); the stop must still happen, once `redeliver_s` has passed."""

    class SignalInFinaliser:
        def __del__(self) -> None:
            os.kill(os.getpid(), signal.SIGTERM)     # the handler raises here, and Python ignores it
            time.sleep(0.05)

    with StopSignals(redeliver_s=0.5) as stop:
        t0 = time.monotonic()
        with pytest.raises(Interrupted, match="SIGTERM"):
            obj = SignalInFinaliser()
            del obj
            gc.collect()
            time.sleep(30)                           # the work the command would go on with
        stop.caught()
        assert 0.3 < time.monotonic() - t0 < 20      # re-delivered, not after the sleep


def test_caught_stops_delivery_and_exit_restores_the_handlers():
    before_int, before_term = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    with StopSignals(redeliver_s=0.2) as stop:
        with pytest.raises(Interrupted):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(5)
        stop.caught()
        time.sleep(1.0)                              # no second delivery after caught()
        os.kill(os.getpid(), signal.SIGINT)          # ignored from now on, until the block ends
        time.sleep(0.2)
    assert signal.getsignal(signal.SIGINT) is before_int and signal.getsignal(signal.SIGTERM) is before_term


def test_redeliver_must_be_positive():
    with pytest.raises(ValueError, match="redeliver_s"):
        StopSignals(redeliver_s=0)
