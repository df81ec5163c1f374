"""Worker processes of the local pools (sweep, budget, demo)."""

from __future__ import annotations

import signal

__all__ = ["ignore_sigint"]


def ignore_sigint() -> None:
    """A pool worker's initializer: Ctrl-C reaches every process of the terminal's group, but
    it is the parent's to answer (one line, exit status 130), not each worker's with a
    traceback; the parent's pool shutdown ends the workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
