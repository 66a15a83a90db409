"""A simulated USB scale on a pseudo-terminal: the byte stream a real one sends.

The scale driver (:mod:`tams_pour.nodes.scale_driver`) opens a serial port by name; a
pseudo-terminal gives it one without hardware. :class:`PtyScale` opens the pair, puts the
terminal side in raw mode (no echo, no line editing: what pyserial sets for a real port) and
keeps a symbolic link to it at a fixed path, as udev keeps ``/dev/serial/by-id/...``. Unplugging
is :meth:`unplug` (both sides closed: the driver's next read fails) and :meth:`plug` (a new
pair behind the same link). Lines written while nobody reads are dropped, as a scale's are.
"""
from __future__ import annotations

import fcntl
import os
import tty

__all__ = ['PtyScale']


class PtyScale:
    def __init__(self, link: str) -> None:
        self.link = link
        self._master: int | None = None
        self._slave: int | None = None
        self.dropped = 0
        self.plug()

    @property
    def device(self) -> str:
        """The terminal the link points to now."""
        return os.readlink(self.link)

    def plug(self) -> None:
        """A new pseudo-terminal behind the link (replacing the link atomically)."""
        if self._master is not None:
            return
        master, slave = os.openpty()
        tty.setraw(slave)
        flags = fcntl.fcntl(master, fcntl.F_GETFL)
        fcntl.fcntl(master, fcntl.F_SETFL, flags | os.O_NONBLOCK)
        self._master, self._slave = master, slave
        temporary = f'{self.link}.{os.getpid()}.tmp'
        if os.path.lexists(temporary):
            os.unlink(temporary)
        os.symlink(os.ttyname(slave), temporary)
        os.replace(temporary, self.link)

    def unplug(self) -> None:
        """Both sides closed: the driver's reads fail, the device is gone."""
        for fd in (self._master, self._slave):
            if fd is not None:
                os.close(fd)
        self._master = self._slave = None

    def send(self, data: bytes) -> None:
        """Bytes from the scale (dropped while unplugged or unread)."""
        if self._master is None:
            self.dropped += 1
            return
        try:
            os.write(self._master, data)
        except (BlockingIOError, OSError):
            self.dropped += 1

    def read_commands(self) -> bytes:
        """What the driver sent the scale (a poll command), b'' if nothing."""
        if self._master is None:
            return b''
        try:
            return os.read(self._master, 1024)
        except (BlockingIOError, OSError):
            return b''

    def close(self) -> None:
        self.unplug()
        if os.path.lexists(self.link):
            os.unlink(self.link)
