"""The `ballbot` CLI on a terminal: a run stopped by Ctrl-C leaves the
screen with its summary and no progress bar, whatever the terminal's width
(the `^C` the terminal echoes must not push the bar out of reach of its
clearing). The terminal is a pseudo-terminal read through `pyte`."""

import fcntl
import os
import pty
import select
import struct
import termios
import time
from pathlib import Path

import pyte
import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("BALLBOT_BIN", ROOT / "target" / "debug" / "ballbot"))
ROWS = 24


def read_for(fd: int, seconds: float) -> bytes:
    """What the terminal shows the user for `seconds`, or until the program ends."""
    out, end = b"", time.monotonic() + seconds
    while time.monotonic() < end:
        ready, _, _ = select.select([fd], [], [], 0.05)
        if ready:
            try:
                chunk = os.read(fd, 65536)
            except OSError:  # the program ended: the terminal is gone
                break
            if not chunk:
                break
            out += chunk
    return out


@pytest.mark.parametrize("columns", [60, 80, 100, 157])
def test_ctrl_c_leaves_the_summary_and_no_progress_bar(columns: int) -> None:
    pid, fd = pty.fork()
    if pid == 0:  # the child: a terminal of that size, then the long run
        fcntl.ioctl(0, termios.TIOCSWINSZ, struct.pack("HHHH", ROWS, columns, 0, 0))
        os.execv(BIN, [str(BIN), "run", "lqr", "--no-log", "--set", "simulation.duration=100000"])
    try:
        # The bar shows after a second of running; Ctrl-C once it is drawn.
        shown = b""
        for _ in range(200):
            shown += read_for(fd, 0.1)
            if b"ms simulated" in shown:
                break
        assert b"ms simulated" in shown, "the bar is drawn on a terminal"
        os.write(fd, b"\x03")  # Ctrl-C, as typed: the terminal echoes ^C
        shown += read_for(fd, 20.0)
    finally:
        _, status = os.waitpid(pid, 0)
        os.close(fd)
    assert os.waitstatus_to_exitcode(status) == 130, "interrupted by SIGINT"
    screen = pyte.Screen(columns, ROWS)
    pyte.ByteStream(screen).feed(shown)
    text = "\n".join(line.rstrip() for line in screen.display)
    assert "outcome       interrupted at t =" in text, text
    assert "ms simulated" not in text, f"the progress bar stayed on screen:\n{text}"
