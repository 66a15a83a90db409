"""Driver of a USB (serial) scale: ``/scale/weight`` in kilograms, as the recordings want.

Reads the scale's lines over a serial port with pyserial, parses them with a line protocol
(:mod:`tams_pour.lab.scale_protocol`: a preset, or a regular expression of your own), and
publishes every reading as it comes, at the scale's own rate:

- ``~output`` (``/scale/weight``, ``std_msgs/Float64``, kg);
- ``~stable_topic`` (``/scale/stable``, ``std_msgs/Bool``): the scale's stability flag of
  the same reading (not published by a protocol without a flag);
- ``~status`` (``/scale/status``, ``std_msgs/String``, latched, 1 Hz and at every change):
  ``reading 10.0 Hz`` (with ``, unstable`` while the scale says so), ``no readings for
  2.0 s``, ``DISCONNECTED: <reason>; retrying every 1.0 s``; a refused line (garbage, an
  overload, an unknown unit) is counted there and logged, never published.

Unplugging is survived: the port is closed and opened again every ``~reconnect`` s until the
scale is back (a udev name such as ``/dev/serial/by-id/...`` stays the same across replugs).

Parameters (private): port (``/dev/ttyUSB0``), baud (9600), parity (N|E|O), preset
(and|sics|ohaus|plain), pattern, unit, stable_flags, unstable_flags (the preset's when not
set), poll (the command sent before each reading; the preset's when not set, '' none),
poll_rate (Hz, 10), timeout (s, 2), reconnect (s, 1), output, stable_topic, status.
"""
from __future__ import annotations

import threading
import time

import rospy
import serial
from std_msgs.msg import Bool, Float64, String

from ..lab.scale_protocol import BadLine, LineProtocol, LineSplitter, protocol_from_options
from ..ros.params import param

PARITIES = {'N': serial.PARITY_NONE, 'E': serial.PARITY_EVEN, 'O': serial.PARITY_ODD}


class ScaleDriver:
    def __init__(self, protocol: LineProtocol, port: str, baud: int = 9600, parity: str = 'N',
                 poll_rate: float = 10.0, timeout: float = 2.0, reconnect: float = 1.0,
                 output: str = '/scale/weight', stable_topic: str = '/scale/stable',
                 status: str = '/scale/status') -> None:
        if parity not in PARITIES:
            raise ValueError(f'~parity: {parity!r} is not one of {sorted(PARITIES)}')
        if not (baud > 0 and poll_rate > 0 and timeout > 0 and reconnect > 0):
            raise ValueError('~baud, ~poll_rate, ~timeout and ~reconnect must be > 0')
        self.protocol, self.port, self.baud, self.parity = protocol, port, baud, parity
        self.poll_rate, self.timeout, self.reconnect = poll_rate, timeout, reconnect
        self.weight_pub = rospy.Publisher(output, Float64, queue_size=20)
        self.stable_pub = (rospy.Publisher(stable_topic, Bool, queue_size=20)
                           if protocol.has_flag else None)
        self.status_pub = rospy.Publisher(status, String, queue_size=5, latch=True)
        self.splitter = LineSplitter()
        self.refused = 0
        self._times: list[float] = []
        self._stable: bool | None = None
        self._problem = 'not opened yet'
        self._said = ''
        self._lock = threading.Lock()

    # -- the port ---------------------------------------------------------------------------

    def run(self) -> None:
        """Read until shutdown, reopening the port after every failure."""
        rospy.Timer(rospy.Duration(1.0), lambda _: self.report(force=True))
        while not rospy.is_shutdown():
            try:
                with serial.Serial(self.port, self.baud, parity=PARITIES[self.parity],
                                   timeout=0.05) as port:
                    port.reset_input_buffer()     # readings from before we listened
                    self.splitter.reset(skip_partial=not self.protocol.poll)
                    self._set_problem('')
                    rospy.loginfo('scale_driver: %s open at %d baud', self.port, self.baud)
                    self._read(port)
            except (serial.SerialException, OSError) as err:
                self._set_problem(f'DISCONNECTED: {err}; retrying every {self.reconnect:.1f} s')
                rospy.sleep(self.reconnect)

    def _read(self, port) -> None:
        next_poll = 0.0
        poll = (self.protocol.poll + '\r\n').encode('ascii') if self.protocol.poll else b''
        while not rospy.is_shutdown():
            if poll and time.monotonic() >= next_poll:
                port.write(poll)
                next_poll = time.monotonic() + 1.0 / self.poll_rate
            data = port.read(max(1, port.in_waiting))
            for line in self.splitter.feed(data):
                self.line(line)
            self.report()

    # -- lines ------------------------------------------------------------------------------

    def line(self, text: str) -> None:
        """One line from the scale: published when it is a reading, else counted and logged."""
        try:
            reading = self.protocol.parse(text)
        except BadLine as err:
            self.refused += 1
            rospy.logwarn_throttle(5.0, f'scale_driver: refused line {self.refused}: {err}')
            return
        self.weight_pub.publish(Float64(data=reading.kg))
        if self.stable_pub is not None and reading.stable is not None:
            self.stable_pub.publish(Bool(data=reading.stable))
        now = time.monotonic()
        with self._lock:
            self._stable = reading.stable
            self._times.append(now)
            while self._times and self._times[0] < now - 2.0:
                self._times.pop(0)

    def _set_problem(self, problem: str) -> None:
        with self._lock:
            self._problem = problem
        self.report()

    def status(self) -> str:
        with self._lock:
            now = time.monotonic()
            if self._problem:
                return self._problem
            if not self._times or now - self._times[-1] > self.timeout:
                since = f'{now - self._times[-1]:.1f} s' if self._times else 'the start'
                text = f'no readings for {since} (port {self.port} open)'
            else:
                recent = [t for t in self._times if t >= now - 1.0]
                text = f'reading {len(recent):.1f} Hz'
                if self._stable is False:
                    text += ', unstable'
            if self.refused:
                text += f'; {self.refused} lines refused'
            return text

    def report(self, force: bool = False) -> None:
        text = self.status()
        kind = text.split(' ', 1)[0]
        if force or kind != self._said.split(' ', 1)[0]:
            if kind == 'DISCONNECTED:' and not self._said.startswith('DISCONNECTED'):
                rospy.logwarn('scale_driver: %s', text)
            self._said = text
            self.status_pub.publish(String(data=text))


def main() -> None:
    rospy.init_node('scale_driver')
    try:
        preset = param('preset', 'and')
        protocol = protocol_from_options(
            preset, param('pattern', ''), param('unit', ''),
            rospy.get_param('~stable_flags', None), rospy.get_param('~unstable_flags', None),
            rospy.get_param('~poll', None))
        driver = ScaleDriver(protocol, param('port', '/dev/ttyUSB0'), param('baud', 9600),
                             param('parity', 'N'), param('poll_rate', 10.0),
                             param('timeout', 2.0), param('reconnect', 1.0),
                             param('output', '/scale/weight'),
                             param('stable_topic', '/scale/stable'),
                             param('status', '/scale/status'))
    except ValueError as err:
        rospy.logfatal('scale_driver: %s', err)
        raise SystemExit(1) from err
    rospy.loginfo('scale_driver: %s, protocol %s%s', driver.port, preset,
                  f' (poll {protocol.poll!r})' if protocol.poll else '')
    driver.run()
