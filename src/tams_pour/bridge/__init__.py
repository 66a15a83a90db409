"""A rosbridge v2 protocol server for ROS 1 (rosbridge_suite is neither in Debian 12 nor on PyPI).

Protocol in :mod:`.session` (no transport), the ROS side shared by all clients in :mod:`.graph`,
message conversion in :mod:`.conversion`, rosapi in :mod:`.rosapi`, the WebSocket transport in
:mod:`.server`, settings and whitelists in :mod:`.config`. roslibjs and roslibpy talk to it as
to rosbridge_suite's ``rosbridge_websocket``.
"""
from .config import BridgeConfig, Whitelist, parse_globs
from .conversion import ConversionError, json_to_message, message_to_json

__all__ = ['BridgeConfig', 'Whitelist', 'parse_globs', 'ConversionError', 'json_to_message',
           'message_to_json']
