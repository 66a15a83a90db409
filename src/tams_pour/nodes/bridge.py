"""The rosbridge v2 WebSocket server (``rosrun tams_pour bridge``; ``launch/web.launch``).

Private parameters (read once, see :class:`tams_pour.bridge.config.BridgeConfig`): address
(127.0.0.1), port (9090), topics_glob, services_glob, params_glob (rosbridge_suite's syntax,
e.g. ``"[/joint_states, /tams_pour/*]"``; default: this package's interfaces), max_message_size
(bytes), max_rate (operations/s per client), rate_burst, default_queue_length,
max_queue_length, max_pending_calls, service_threads, ping_interval (s), linger (s),
client_call_timeout (s a ROS call of a service a client serves waits for its answer),
allowed_origins (globs of the Origin headers a WebSocket may bring: the page's own, default
``[http://localhost:8000, http://127.0.0.1:8000]``), allow_no_origin (true: clients that send
none, which browsers always do), read_only_params (``[/trajectory_server/*]``: readable, never
set).
"""
from __future__ import annotations

from dataclasses import fields
from typing import Any

import rospy

from ..bridge.config import BridgeConfig, Whitelist, parse_globs
from ..ros.params import param

GLOBS = {'topics': 'topics_glob', 'services': 'services_glob', 'params': 'params_glob'}
LISTS = ('read_only_params', 'allowed_origins')       # the same syntax, plain tuples


def read_bridge_config() -> BridgeConfig:
    """``~<name>`` for every field of :class:`BridgeConfig`; the whitelists from ``~*_glob``."""
    defaults = BridgeConfig()
    values: dict[str, Any] = {}
    for f in fields(BridgeConfig):
        if f.name in GLOBS:
            given = rospy.get_param('~' + GLOBS[f.name], None)
            values[f.name] = (getattr(defaults, f.name) if given is None
                              else Whitelist(parse_globs(given, '~' + GLOBS[f.name])))
        elif f.name in LISTS:
            given = rospy.get_param('~' + f.name, None)
            values[f.name] = (getattr(defaults, f.name) if given is None
                              else parse_globs(given, '~' + f.name))
        else:
            values[f.name] = param(f.name, getattr(defaults, f.name))
    return BridgeConfig(**values)


def main() -> None:
    from ..bridge.server import BridgeServer
    from ..ros.event_loop import spin_event_loop
    rospy.init_node('bridge', disable_signals=True)
    try:
        config = read_bridge_config()
        server = BridgeServer(config)
    except (ValueError, OSError) as err:
        rospy.logfatal('bridge: %s', err)
        raise SystemExit(1) from err
    rospy.loginfo('bridge: rosbridge v2 on ws://%s:%d (topics %s, services %s, params %s)',
                  config.address, config.port, list(config.topics.globs),
                  list(config.services.globs), list(config.params.globs))
    try:
        spin_event_loop()
    finally:
        server.stop()
        rospy.signal_shutdown('bridge stopped')
