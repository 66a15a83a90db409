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
           'READ_ONLY_PARAMS', 'DEFAULT_ORIGINS', 'parse_globs']

# What the page uses: the cell's state, the pourer's and the trajectory server's interfaces
# and their actions' topics (roslibjs's ActionClient goes through goal/cancel/status/...).
DEFAULT_TOPICS = ('/joint_states', '/tf', '/tf_static', '/client_count', '/tams_pour/*',
                  '/showTrajectory/*', '/pourAmount/*', '/serve/*', '/glass_scale/weight',
                  '/robotiq_ft_wrench')
# /gripperControl/force_open is left out on purpose: letting go in mid-air stays a ROS-side act.
# ~reload is left out too: it makes the server take its (possibly changed) limits and safety
# settings, which the page may read but never set.
DEFAULT_SERVICES = ('/pour', '/pourHumanly', '/smooth', '/gripperControl', '/tams_pour/*',
                    '/rosapi/*')
DEFAULT_PARAMS = ('/trajectory_server/*', '/tams_pour/*')
#: readable through the bridge, never written or deleted: the arm's limits and safety settings
READ_ONLY_PARAMS = ('/trajectory_server/*',)
#: the page's own origins (web_page on its default port); a browser sends its page's origin
DEFAULT_ORIGINS = ('http://localhost:8000', 'http://127.0.0.1:8000')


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
    # globs that stay read-only however params_glob is set
    read_only_params: tuple[str, ...] = READ_ONLY_PARAMS
    # the Origin headers a WebSocket may come with (globs; a browser page of any other site is
    # refused: cross-site WebSocket hijacking), and whether a client that sends none (a
    # script, roslibpy, a ROS tool: not a browser) may connect
    allowed_origins: tuple[str, ...] = DEFAULT_ORIGINS
    allow_no_origin: bool = True
    max_message_size: int = 16 * 2 ** 20   # bytes of one incoming frame (a large /smooth fits)
    max_rate: float = 200.0            # incoming operations per second and client (sustained)
    rate_burst: int = 500              # ... and in one burst
    default_queue_length: int = 100    # outgoing messages kept per subscription and client
    max_queue_length: int = 1000       # the most a client may ask for (queue_length)
    max_pending_calls: int = 32        # service calls a client may have unanswered at once
    service_threads: int = 16          # calls to ROS services run on this many threads
    ping_interval: float = 10.0        # s between WebSocket pings; no pong for 3 of them: closed
    linger: float = 5.0                # s a ROS publisher/subscriber outlives its last client
    client_call_timeout: float = 30.0  # s a ROS call of a client's service waits for its answer

    def origin_refusal(self, origin: str | None) -> str:
        """'' when a WebSocket with the Origin header ``origin`` (None: none sent) may open,
        else the reason it may not."""
        if not origin:
            return '' if self.allow_no_origin else (
                'a connection without an Origin header is not allowed (~allow_no_origin)')
        if any(fnmatch.fnmatchcase(origin, g) for g in self.allowed_origins):
            return ''
        return (f'origin {origin} is not allowed (~allowed_origins: '
                f'{", ".join(self.allowed_origins) or "none"})')

    def read_only(self, name: str) -> bool:
        """A parameter the bridge may read but never set or delete: one a read-only glob
        matches, or a namespace holding one (setting ``/trajectory_server`` would replace
        every ``/trajectory_server/*``)."""
        name = '/' + name.strip('/')
        for glob in self.read_only_params:
            if fnmatch.fnmatchcase(name, glob):
                return True
            namespace = '/' + glob.split('*')[0].split('?')[0].split('[')[0].strip('/')
            if name == '/' or namespace == name or namespace.startswith(name + '/'):
                return True
        return False

    def __post_init__(self) -> None:
        if not 0 < self.port < 65536:
            raise ValueError(f'~port: expected 1..65535, got {self.port}')
        for name in ('max_message_size', 'rate_burst', 'default_queue_length',
                     'max_queue_length', 'max_pending_calls', 'service_threads'):
            if getattr(self, name) < 1:
                raise ValueError(f'~{name}: expected at least 1, got {getattr(self, name)}')
        for name in ('max_rate', 'ping_interval', 'client_call_timeout'):
            if not getattr(self, name) > 0:
                raise ValueError(f'~{name}: expected a positive number, got {getattr(self, name)}')
        if self.linger < 0:
            raise ValueError(f'~linger: expected at least 0 s, got {self.linger}')
