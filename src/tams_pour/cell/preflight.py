"""The preflight checklist's judgements, without ROS: what ``rosrun tams_pour preflight``
gathers from the cell (message stamps, readings, the driver's state) is judged here into
:class:`Check` lines, each with the fix for a failure.

A topic's rate is judged by its messages' stamps where they have them (arrivals bunch after a
backlog), else by their arrivals; a topic that sends nothing in the window fails with what
publishes it. Times in seconds, masses in kg, forces in N.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ['Check', 'rate_check', 'stable_check', 'holding_check', 'definition_checks',
           'report']


@dataclass(frozen=True)
class Check:
    """One line of the checklist: ``name``, passed or not, what was seen, the fix."""

    name: str
    ok: bool
    seen: str
    fix: str = ''

    def line(self) -> str:
        mark = ' ok ' if self.ok else 'FAIL'
        tail = '' if self.ok or not self.fix else f'\n        fix: {self.fix}'
        return f'[{mark}] {self.name}: {self.seen}{tail}'


def rate_check(name: str, times: Sequence[float], minimum: float, window: float,
               source: str) -> Check:
    """``times`` (s) of the messages of ``window`` s: at least ``minimum`` Hz."""
    t = np.sort(np.asarray(times, dtype=float))
    if len(t) < 2:
        return Check(name, False, f'{len(t)} message(s) in {window:.1f} s',
                     f'start {source} (is it on this master, under this name?)')
    rate = (len(t) - 1) / (t[-1] - t[0]) if t[-1] > t[0] else float('inf')
    ok = rate >= minimum
    return Check(name, ok, f'{rate:.0f} Hz (at least {minimum:.0f})',
                 '' if ok else f'{source} is slower than it should be: a loaded host, or its '
                               f'rate parameter')


def stable_check(name: str, readings: Sequence[float], spread: float) -> Check:
    """Readings (kg) varying by at most ``spread`` kg."""
    r = np.asarray(readings, dtype=float)
    if len(r) == 0:
        return Check(name, False, 'no reading', 'connect the scale and start its driver')
    seen = float(np.ptp(r))
    ok = seen <= spread
    return Check(name, ok, f'{r[-1] * 1000:.1f} g, varying {seen * 1000:.1f} g (at most '
                           f'{spread * 1000:.1f} g)',
                 '' if ok else 'the scale is moving: keep the table and the glass still, '
                               'away from draughts')


def holding_check(name: str, force: Sequence[float], empty_mass: float,
                  gravity: float = 9.81) -> Check:
    """The wrist sensor's force magnitudes (N): the bottle's weight, at least 80 % of its
    empty mass's (the gripper holds it)."""
    f = np.asarray(force, dtype=float)
    if len(f) == 0:
        return Check(name, False, 'no wrench', 'start the FT sensor driver')
    held = float(np.median(f)) / gravity
    ok = held >= 0.8 * empty_mass
    return Check(name, ok, f'{held * 1000:.0f} g on the wrist (the empty bottle '
                           f'{empty_mass * 1000:.0f} g)',
                 '' if ok else 'put the bottle in the gripper (gripper_control close) or zero '
                               'the sensor with the gripper empty first')


def definition_checks(wanted: dict[str, tuple[str, str]],
                      seen: dict[str, dict[str, str]]) -> list[Check]:
    """Each interface's definition as its publishers or its server state it: ``wanted`` maps
    a topic or service to (type, md5) of this package's build, ``seen`` to {md5: type} of
    what answered (empty: nothing did, which the rate checks name). A failing line for each
    mismatch, or one line saying how many answered, all alike."""
    checks, same = [], 0
    for name, (kind, md5) in wanted.items():
        other = {m: t for m, t in seen.get(name, {}).items() if m != md5}
        if not other:
            same += name in seen and bool(seen[name])
            continue
        said = ', '.join(f'{t} md5 {m}' for m, t in sorted(other.items()))
        checks.append(Check(f'{name} definition', False,
                            f'{said}; this package has {kind} md5 {md5}',
                            'the driver was built against another definition of the message: '
                            'build it against the same release (compat/ holds the real ones)'))
    return checks or [Check('message definitions', True,
                            f'{same} of {len(wanted)} interfaces answered, md5-identical to '
                            f'this package\'s')]


def report(checks: Sequence[Check]) -> tuple[str, bool]:
    """The checklist's text and whether every check passed."""
    failed = [c for c in checks if not c.ok]
    lines = [c.line() for c in checks]
    lines.append(f'preflight: {len(checks) - len(failed)} of {len(checks)} passed' +
                 (f'; failed: {", ".join(c.name for c in failed)}' if failed else ''))
    return '\n'.join(lines), not failed
