"""The line protocols of USB scales: bytes off a serial port to weights in kilograms.

Kitchen and lab scales with a USB (serial) port send one line per reading, either on their
own (continuous mode) or when asked (a poll command). The line carries the weight, its unit
and usually a stability flag. A :class:`LineProtocol` is a regular expression with the named
groups ``value``, optionally ``unit`` and ``flag``, and the flags that mean stable and
unstable; :data:`PRESETS` has the common formats:

========  ==============================  ============================  =============
preset    stable line                      unstable line                 poll command
========  ==============================  ============================  =============
``and``   ``ST,+00123.45  g``              ``US,+00123.45  g``           none
``sics``  ``S S     123.45 g``             ``S D     123.45 g``          ``SI``
``ohaus`` ``   123.45 g``                  ``   123.45 g ?``             ``IP``
``plain`` ``123.45 g``                     (no flag: stability unknown)  none
========  ==============================  ============================  =============

(A&D and most unbranded scales use the ``ST``/``US`` header, ``OL`` for an overload;
Mettler Toledo's MT-SICS answers ``S S`` stable and ``S D`` dynamic; Ohaus marks an unstable
reading with ``?``.) :class:`LineSplitter` cuts the byte stream into lines whatever arrives
in one read (half lines, several lines, garbage). Nothing here touches a port; the driver
node (:mod:`tams_pour.nodes.scale_driver`) does. pyserial has no protocol layer, and the
scales' own SDKs are vendor-specific, so this small parser is hand-written.
"""
from __future__ import annotations

import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass

__all__ = ['UNITS', 'LineProtocol', 'ScaleReading', 'PRESETS', 'protocol_from_options',
           'LineSplitter', 'BadLine', 'format_line']

#: kilograms per unit, the units scales send (case-insensitive)
UNITS = {'kg': 1.0, 'g': 1e-3, 'mg': 1e-6, 'lb': 0.45359237, 'oz': 0.028349523125,
         'ct': 2e-4}
_NUMBER = r'[+-]?\s*\d+(?:\.\d*)?|[+-]?\s*\.\d+'


class BadLine(ValueError):
    """A line that is not a reading (garbage, an overload, an unknown unit); the message says
    why."""


@dataclass(frozen=True)
class ScaleReading:
    """One reading: ``kg`` the weight, ``stable`` the scale's flag (None: the protocol has
    none), ``line`` as received."""

    kg: float
    stable: bool | None
    line: str


@dataclass(frozen=True)
class LineProtocol:
    """A scale's reading line.

    Attributes
    ----------
    pattern : str
        Regular expression matched against the whole line (without its end of line); named
        groups ``value`` (required), ``unit`` and ``flag`` (optional).
    unit : str
        The unit when the line carries none (a key of :data:`UNITS`).
    stable_flags, unstable_flags : tuple of str
        Values of ``flag`` meaning stable and unstable; any other flag value is refused as
        not a reading (e.g. ``OL``, overload). With ``flag`` optional in the pattern, a line
        without it is stable when ``stable_flags`` contains ``''``.
    poll : str
        Sent before each reading (``''``: the scale sends on its own); ``\\r\\n`` is added.
    """

    pattern: str
    unit: str = 'g'
    stable_flags: tuple[str, ...] = ()
    unstable_flags: tuple[str, ...] = ()
    poll: str = ''

    def __post_init__(self) -> None:
        try:
            compiled = re.compile(self.pattern)
        except re.error as err:
            raise ValueError(f'scale line pattern {self.pattern!r}: {err}') from err
        if 'value' not in compiled.groupindex:
            raise ValueError(f'scale line pattern {self.pattern!r}: needs a named group '
                             '(?P<value>...)')
        if self.unit.lower() not in UNITS:
            raise ValueError(f'scale unit {self.unit!r}: not one of {sorted(UNITS)}')
        object.__setattr__(self, '_regex', compiled)

    @property
    def has_flag(self) -> bool:
        return bool(self.stable_flags or self.unstable_flags)

    def parse(self, line: str) -> ScaleReading:
        """The reading in ``line``; raises :class:`BadLine` with the reason."""
        text = line.strip('\r\n')
        match = self._regex.fullmatch(text)            # type: ignore[attr-defined]
        if match is None:
            raise BadLine(f'not a reading of this protocol: {_shown(text)}')
        groups = match.groupdict()
        unit = (groups.get('unit') or self.unit).strip()
        factor = UNITS.get(unit.lower())
        if factor is None:
            raise BadLine(f'unknown unit {unit!r} in {_shown(text)} (known: {sorted(UNITS)})')
        stable: bool | None = None
        if self.has_flag:
            flag = (groups.get('flag') or '').strip()
            if flag in self.stable_flags:
                stable = True
            elif flag in self.unstable_flags:
                stable = False
            else:
                raise BadLine(f'flag {flag!r} is neither stable {list(self.stable_flags)} '
                              f'nor unstable {list(self.unstable_flags)}: {_shown(text)}')
        value = float(groups['value'].replace(' ', ''))
        return ScaleReading(value * factor, stable, text)


def _shown(text: str, limit: int = 60) -> str:
    shown = repr(text)
    return shown if len(shown) <= limit else shown[:limit] + '...'


PRESETS: dict[str, LineProtocol] = {
    'and': LineProtocol(rf'(?P<flag>ST|US|OL|QT),\s*(?P<value>{_NUMBER})\s*(?P<unit>[A-Za-z]+)\s*',
                        stable_flags=('ST',), unstable_flags=('US',)),
    'sics': LineProtocol(rf'S\s+(?P<flag>[SD])\s+(?P<value>{_NUMBER})\s+(?P<unit>[A-Za-z]+)\s*',
                         stable_flags=('S',), unstable_flags=('D',), poll='SI'),
    'ohaus': LineProtocol(rf'\s*(?P<value>{_NUMBER})\s*(?P<unit>[A-Za-z]+)\s*(?P<flag>\?)?\s*',
                          stable_flags=('',), unstable_flags=('?',), poll='IP'),
    'plain': LineProtocol(rf'\s*(?P<value>{_NUMBER})\s*(?P<unit>[A-Za-z]+)?\s*'),
}


def format_line(preset: str, kg: float, stable: bool = True) -> bytes:
    """A reading as a scale of ``preset`` sends it, in grams, with its line end (what the
    simulated scale plays; the parser's round trip)."""
    grams = kg * 1000.0
    if preset == 'and':
        text = f'{"ST" if stable else "US"},{grams:+09.1f}  g'
    elif preset == 'sics':
        text = f'S {"S" if stable else "D"} {grams:10.1f} g'
    elif preset == 'ohaus':
        text = f'{grams:10.1f} g{"" if stable else " ?"}'
    elif preset == 'plain':
        text = f'{grams:.1f} g'
    else:
        raise ValueError(f'scale preset {preset!r}: not one of {sorted(PRESETS)}')
    return (text + '\r\n').encode('ascii')


def protocol_from_options(preset: str = 'and', pattern: str = '', unit: str = '',
                          stable_flags: Iterable[str] | None = None,
                          unstable_flags: Iterable[str] | None = None,
                          poll: str | None = None) -> LineProtocol:
    """A preset of :data:`PRESETS`, with any of its fields replaced (an empty ``pattern`` or
    ``unit`` and None keep the preset's); raises ValueError naming the bad option."""
    if preset not in PRESETS:
        raise ValueError(f'scale preset {preset!r}: not one of {sorted(PRESETS)}')
    base = PRESETS[preset]
    return LineProtocol(pattern or base.pattern, unit or base.unit,
                        base.stable_flags if stable_flags is None else tuple(stable_flags),
                        base.unstable_flags if unstable_flags is None else tuple(unstable_flags),
                        base.poll if poll is None else poll)


class LineSplitter:
    """Cuts a byte stream into text lines (``\\r\\n``, ``\\n`` or ``\\r`` end a line).

    Bytes that are not ASCII are kept as U+FFFD, so a line of garbage is seen as one (and
    refused by the protocol) rather than dropped unseen. A line longer than ``max_length``
    without an end is cut off (a stream of garbage without line ends must not grow the
    buffer).
    """

    def __init__(self, max_length: int = 256) -> None:
        self.max_length = max_length
        self._buffer = b''
        self._skip = False
        self.overflows = 0

    def feed(self, data: bytes) -> Iterator[str]:
        """The lines completed by ``data`` (empty lines skipped)."""
        self._buffer += data
        while True:
            ends = [i for i in (self._buffer.find(b'\n'), self._buffer.find(b'\r')) if i >= 0]
            if not ends:
                break
            end = min(ends)
            line, self._buffer = self._buffer[:end], self._buffer[end + 1:]
            if self._skip:                # the tail of a line begun before the reset
                self._skip = False
                continue
            if line:
                yield line.decode('ascii', errors='replace')
        if len(self._buffer) > self.max_length:
            self.overflows += 1
            self._buffer = b''

    def reset(self, skip_partial: bool = True) -> None:
        """Start again on an opened port. With ``skip_partial`` (a scale that sends on its
        own) what comes up to the first line end is the tail of a line the scale began before
        (cut, ``52.3 g`` of ``652.3 g``), and is skipped; a polled scale sends nothing unasked."""
        self._buffer = b''
        self._skip = skip_partial
