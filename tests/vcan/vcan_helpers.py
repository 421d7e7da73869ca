"""Helpers of the vcan tests: can-utils as real peers, sentinel-delimited receiving."""

from __future__ import annotations

import subprocess
import threading
import time

import can
import pytest

CHANNEL = "vcan0"
#: an id no test uses for payload: marks "recorder is listening" and "end of traffic"
SENTINEL_ID = 0x7FF
#: bytes of receive queue candump asks for (``-r``; SO_RCVBUFFORCE as root): the default few
#: hundred frames overflow while the test process that reads candump's pipe is descheduled
RECORDER_QUEUE_BYTES = 16 << 20
TIMEOUT_S = 10.0  # generous: the emulated VM is slow, and nothing here is timed


def ip_link(*args: str) -> None:
    """``ip link ...`` (needs CAP_NET_ADMIN: root natively, always so in the VM)."""
    done = subprocess.run(["ip", "link", *args], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        pytest.fail(f"ip link {' '.join(args)} failed: {done.stderr.strip()}", pytrace=False)


def recv_all(bus: can.BusABC, until_id: int = SENTINEL_ID) -> list[can.Message]:
    """Frames received up to (not including) the first with ``until_id``; fails on a timeout."""
    frames = []
    while True:
        msg = bus.recv(timeout=TIMEOUT_S)
        if msg is None:
            pytest.fail(f"no frame with id {until_id:#x} within {TIMEOUT_S} s; got {frames}")
        if msg.arbitration_id == until_id and not msg.is_extended_id:
            return frames
        frames.append(msg)


class Candump:
    """``candump -L`` on vcan0 in the background; what it printed between two sentinel frames.

    Sentinels with data ``01`` are sent until candump prints one (then it is listening); one with
    data ``02`` marks the end. Everything between the last ``01`` and the ``02`` is the recording.
    """

    START, END = f"{SENTINEL_ID:03X}#01", f"{SENTINEL_ID:03X}#02"

    def __init__(self, channel: str, tx: can.BusABC) -> None:
        self.tx = tx
        self.proc = subprocess.Popen(
            ["candump", "-L", "-r", str(RECORDER_QUEUE_BYTES), channel],
            stdout=subprocess.PIPE, text=True, bufsize=1,
        )  # fmt: skip
        self.lines: list[str] = []
        #: frames candump's socket dropped (its ``DROPCOUNT`` lines: SO_RXQ_OVFL), not recorded
        self.dropped = 0
        self._listening = threading.Event()
        self._ended = threading.Event()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            if line.startswith("DROPCOUNT:"):  # "DROPCOUNT: dropped N CAN frame(s) on ..."
                self.dropped += int(line.split()[2])
                continue
            self.lines.append(line.rstrip("\n"))
            if line.rstrip().endswith(self.START):
                self._listening.set()
            elif line.rstrip().endswith(self.END):
                self._ended.set()

    def _sentinel(self, data: int) -> None:
        self.tx.send(can.Message(arbitration_id=SENTINEL_ID, data=[data], is_extended_id=False))

    def wait_listening(self) -> None:
        """Send start sentinels until candump prints one: from then on it records everything."""
        deadline = time.monotonic() + TIMEOUT_S
        while not self._listening.wait(0.1):
            if time.monotonic() > deadline or self.proc.poll() is not None:
                pytest.fail(f"candump did not start listening: {self.lines}")
            self._sentinel(0x01)

    def close(self) -> None:
        """Stop candump (if still running) and close its pipe."""
        if self.proc.poll() is None:
            self.proc.terminate()
        self.proc.wait(TIMEOUT_S)
        self._reader.join(TIMEOUT_S)
        assert self.proc.stdout is not None
        self.proc.stdout.close()

    def stop(self) -> list[str]:
        """Send the end sentinel, wait until candump prints it, stop candump; the lines between."""
        self._sentinel(0x02)
        if not self._ended.wait(TIMEOUT_S):
            pytest.fail(f"candump did not record the end marker: {self.lines}")
        self.close()
        end = next(i for i, ln in enumerate(self.lines) if ln.endswith(self.END))
        start = max(i for i, ln in enumerate(self.lines[:end]) if ln.endswith(self.START))
        return self.lines[start + 1 : end]


def run_tool(*argv: str) -> subprocess.CompletedProcess[str]:
    """Run a can-utils tool to completion; fails the test with its stderr if it fails."""
    done = subprocess.run(argv, capture_output=True, text=True, timeout=60, check=False)
    if done.returncode != 0:
        pytest.fail(f"{' '.join(argv)} exited {done.returncode}: {done.stderr.strip()}")
    return done
