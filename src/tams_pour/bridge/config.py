"""The bridge's settings, read once into a typed record, and its glob whitelists.

The whitelists use rosbridge_suite's parameter syntax so that a launch file written for one
works for the other: a string ``"[/joint_states, /tams_pour/*]"`` (quotes around the names
allowed) or a YAML list; each entry is an :func:`fnmatch.fnmatch` pattern (``*`` also matches
``/``). As in rosbridge_suite, an empty whitelist (``""`` or ``[]``) restricts nothing; our
default is not empty, it lists this package's interfaces only (:data:`DEFAULT_TOPICS`, ...).
"""
from __future__ import annotations

import fnmatch
from dataclasses import dataclass, field
from typing import Any

__all__ = ['Whitelist', 'BridgeConfig', 'DEFAULT_TOPICS', 'DEFAULT_SERVICES', 'DEFAULT_PARAMS',
           'parse_globs']

# What the page uses: the cell's state, the pourer's and the trajectory server's interfaces
# and their actions' topics (roslibjs's ActionClient goes through goal/cancel/status/...).
DEFAULT_TOPICS = ('/joint_states', '/tf', '/tf_static', '/client_count', '/tams_pour/*',
                  '/showTrajectory/*', '/pourAmount/*', '/glass_scale/weight',
                  '/ft_sensor/wrench')
# /gripperControl/force_open is left out on purpose: letting go in mid-air stays a ROS-side act.
DEFAULT_SERVICES = ('/pour', '/pourHumanly', '/smooth', '/gripperControl', '/tams_pour/*',
                    '/trajectory_server/reload', '/rosapi/*')
DEFAULT_PARAMS = ('/trajectory_server/*', '/tams_pour/*')


def parse_globs(value: Any, name: str) -> tuple[str, ...]:
    """rosbridge_suite's glob parameter (string ``"[a, b]"`` or a list) as a tuple of patterns."""
    if isinstance(value, (list, tuple)):
        items = [str(v) for v in value]
    elif isinstance(value, str):
        text = value.strip()
        if text.startswith('[') and text.endswith(']'):
            text = text[1:-1]
        elif text.startswith('[') or text.endswith(']'):
            raise ValueError(f'{name}: unbalanced brackets in {value!r}')
        items = text.split(',')
    else:
        raise ValueError(f'{name}: expected a list of globs or a string "[a, b]", got {value!r}')
    globs = tuple(item.strip().strip('\'"').strip() for item in items)
    return tuple(g for g in globs if g)


@dataclass(frozen=True)
class Whitelist:
    """Names allowed by at least one glob; an empty whitelist allows every name."""

    globs: tuple[str, ...]

    def allows(self, name: str) -> bool:
        return not self.globs or any(fnmatch.fnmatchcase(name, g) for g in self.globs)


@dataclass(frozen=True)
class BridgeConfig:
    """Private parameters of the bridge node (same names; seconds, bytes, messages)."""

    address: str = '127.0.0.1'         # loopback only unless asked: the bridge has no auth
    port: int = 9090
    topics: Whitelist = field(default_factory=lambda: Whitelist(DEFAULT_TOPICS))
    services: Whitelist = field(default_factory=lambda: Whitelist(DEFAULT_SERVICES))
    params: Whitelist = field(default_factory=lambda: Whitelist(DEFAULT_PARAMS))
    max_message_size: int = 16 * 2 ** 20   # bytes of one incoming frame (a large /smooth fits)
    max_rate: float = 200.0            # incoming operations per second and client (sustained)
    rate_burst: int = 500              # ... and in one burst
    default_queue_length: int = 100    # outgoing messages kept per subscription and client
    max_queue_length: int = 1000       # the most a client may ask for (queue_length)
    max_pending_calls: int = 32        # service calls a client may have unanswered at once
    service_threads: int = 16          # calls to ROS services run on this many threads
    ping_interval: float = 10.0        # s between WebSocket pings; no pong for 3 of them: closed
    linger: float = 5.0                # s a ROS publisher/subscriber outlives its last client

    def __post_init__(self) -> None:
        if not 0 < self.port < 65536:
            raise ValueError(f'~port: expected 1..65535, got {self.port}')
        for name in ('max_message_size', 'rate_burst', 'default_queue_length',
                     'max_queue_length', 'max_pending_calls', 'service_threads'):
            if getattr(self, name) < 1:
                raise ValueError(f'~{name}: expected at least 1, got {getattr(self, name)}')
        for name in ('max_rate', 'ping_interval'):
            if not getattr(self, name) > 0:
                raise ValueError(f'~{name}: expected a positive number, got {getattr(self, name)}')
        if self.linger < 0:
            raise ValueError(f'~linger: expected at least 0 s, got {self.linger}')
