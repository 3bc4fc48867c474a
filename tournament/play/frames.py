"""Reading a strategy process's messages against a deadline.

``multiprocessing.connection.Connection.recv_bytes`` blocks until a message is whole: a process
that sends half a message and stops would stall its reader for ever. ``Frames`` reads the same
framing (a 4-byte big-endian signed length, or -1 and an 8-byte length, then the bytes) from
whatever has arrived, so that a message begun but not finished by the deadline is no message.
"""

from __future__ import annotations

import os
import select
import struct
import time

CHUNK = 1 << 16


class Frames:
    """The messages arriving on one file descriptor, taken whole."""

    def __init__(self, fd: int, max_size: int) -> None:
        self.fd = fd
        self.max_size = max_size
        self.buffer = bytearray()
        self.poller = select.poll()
        self.poller.register(fd, select.POLLIN | select.POLLHUP | select.POLLERR)

    def pop(self) -> bytes | None:
        """The next whole message already read, or None; OSError for a length over the
        maximum (as ``recv_bytes`` says it: "bad message length")."""
        buf = self.buffer
        if len(buf) < 4:
            return None
        (size,) = struct.unpack_from("!i", buf)
        head = 4
        if size == -1:
            if len(buf) < 12:
                return None
            (size,) = struct.unpack_from("!Q", buf, 4)
            head = 12
        if size < 0 or size > self.max_size:
            raise OSError("bad message length")
        if len(buf) < head + size:
            return None
        message = bytes(buf[head:head + size])
        del buf[:head + size]
        return message

    def feed(self) -> None:
        """Read what has arrived (the caller has seen the descriptor readable); EOFError at
        the end of the stream."""
        chunk = os.read(self.fd, CHUNK)
        if not chunk:
            raise EOFError("the connection was closed")
        self.buffer += chunk

    def ready(self, timeout_ms: int | None) -> bool:
        """Whether the descriptor is readable (or closed) within ``timeout_ms`` (None: wait)."""
        return bool(self.poller.poll(timeout_ms))

    def receive(self, deadline: float | None) -> bytes | None:
        """The next whole message, or None if ``deadline`` (a ``time.monotonic()`` value;
        None: none) passes first."""
        while (message := self.pop()) is None:
            if deadline is None:
                self.ready(None)
            else:
                left = deadline - time.monotonic()
                if left <= 0 or not self.ready(max(1, int(left * 1000 + 0.999))):
                    return None
            self.feed()
        return message
