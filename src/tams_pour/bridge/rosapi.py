"""The rosapi services roslibjs and roslibpy call, answered inside the bridge.

rosbridge_suite runs them in a separate ``rosapi`` node with its own message package; neither
is in Debian, and a client only sees the JSON, so the bridge answers ``/rosapi/<name>`` itself
with the same request and response fields (rosapi's ``srv/*.srv``). Parameter values travel as
JSON text both ways (``get_param`` answers ``{"value": "<json>"}``, ``set_param`` takes
``{"name", "value": "<json>"}``), as roslibjs's ``ROSLIB.Param`` expects. Names outside the
whitelists are left out of lists and refused for single lookups, as rosbridge_suite does.

The handlers block on the master: call them from a worker thread.
"""
from __future__ import annotations

import json
from collections.abc import Callable

import rosgraph
import rospy

from .config import BridgeConfig

__all__ = ['ROSAPI_PREFIX', 'RosapiError', 'Rosapi']

ROSAPI_PREFIX = '/rosapi/'


class RosapiError(ValueError):
    """A rosapi request that is refused or cannot be answered."""


class Rosapi:
    """``/rosapi/*`` answered from the master and the parameter server."""

    def __init__(self, config: BridgeConfig, caller_id: str) -> None:
        self.config = config
        self.master = rosgraph.Master(caller_id)
        self.handlers: dict[str, Callable[[dict], dict]] = {
            'topics': self.topics, 'topic_type': self.topic_type,
            'topics_for_type': self.topics_for_type, 'services': self.services,
            'service_type': self.service_type, 'nodes': self.nodes,
            'action_servers': self.action_servers, 'publishers': self.publishers,
            'subscribers': self.subscribers, 'get_param': self.get_param,
            'set_param': self.set_param, 'has_param': self.has_param,
            'delete_param': self.delete_param, 'get_param_names': self.get_param_names,
            'get_time': self.get_time}

    def call(self, service: str, args: dict) -> dict:
        name = service[len(ROSAPI_PREFIX):]
        handler = self.handlers.get(name)
        if handler is None:
            raise RosapiError(f'{service}: not provided by this bridge (it answers '
                              f'{", ".join(ROSAPI_PREFIX + n for n in sorted(self.handlers))})')
        try:
            return handler(args)
        except rosgraph.MasterError as err:
            raise RosapiError(f'{service}: {err}') from err
        except OSError as err:
            raise RosapiError(f'{service}: cannot reach the master: {err}') from err

    # -- graph -------------------------------------------------------------------------------

    def _topic_types(self, published: bool = True) -> list[tuple[str, str]]:
        """(topic, type) of the topics someone publishes, or (``published`` False) of every
        topic the master knows a type of: the master keeps a topic's type after its last
        publisher left, and listing those showed a topic a client had unadvertised for as
        long as the master ran."""
        pairs = (self.master.getPublishedTopics('/') if published else
                 self.master.getTopicTypes())
        return sorted((t, kind) for t, kind in pairs if self.config.topics.allows(t))

    def topics(self, args: dict) -> dict:
        """The topics being published (rosapi's ``topics``)."""
        pairs = self._topic_types()
        return {'topics': [t for t, _ in pairs], 'types': [k for _, k in pairs]}

    def topic_type(self, args: dict) -> dict:
        topic = _text(args, 'topic')
        if not self.config.topics.allows(topic):
            raise RosapiError(f'topic {topic} is not in the bridge\'s topics_glob')
        return {'type': dict(self._topic_types(published=False)).get(topic, '')}

    def topics_for_type(self, args: dict) -> dict:
        kind = _text(args, 'type')
        return {'topics': [t for t, k in self._topic_types() if k == kind]}

    def _state(self) -> tuple[list, list, list]:
        publishers, subscribers, services = self.master.getSystemState()
        return publishers, subscribers, services

    def services(self, args: dict) -> dict:
        _, _, services = self._state()
        return {'services': sorted(s for s, _ in services if self.config.services.allows(s))}

    def service_type(self, args: dict) -> dict:
        import rosservice
        service = _text(args, 'service')
        if not self.config.services.allows(service):
            raise RosapiError(f'service {service} is not in the bridge\'s services_glob')
        try:
            return {'type': rosservice.get_service_type(service) or ''}
        except rosservice.ROSServiceIOException as err:
            raise RosapiError(f'service {service}: {err}') from err

    def nodes(self, args: dict) -> dict:
        names: set[str] = set()
        for group in self._state():
            for _, nodes in group:
                names.update(nodes)
        return {'nodes': sorted(names)}

    def action_servers(self, args: dict) -> dict:
        """Namespaces that publish status, feedback and result and subscribe goal and cancel."""
        publishers, subscribers, _ = self._state()
        published = {t for t, _ in publishers}
        subscribed = {t for t, _ in subscribers}
        spaces = {t.rsplit('/', 1)[0] for t in published if t.endswith('/status')}
        return {'action_servers': sorted(
            s for s in spaces
            if {f'{s}/feedback', f'{s}/result'} <= published
            and {f'{s}/goal', f'{s}/cancel'} <= subscribed
            and self.config.topics.allows(s + '/goal'))}

    def publishers(self, args: dict) -> dict:
        topic = _text(args, 'topic')
        publishers, _, _ = self._state()
        return {'publishers': next((sorted(n) for t, n in publishers if t == topic), [])}

    def subscribers(self, args: dict) -> dict:
        topic = _text(args, 'topic')
        _, subscribers, _ = self._state()
        return {'subscribers': next((sorted(n) for t, n in subscribers if t == topic), [])}

    # -- parameters --------------------------------------------------------------------------

    def _param_name(self, args: dict) -> str:
        name = _text(args, 'name')
        if not name.startswith('/'):
            name = '/' + name
        if not self.config.params.allows(name):
            raise RosapiError(f'parameter {name} is not in the bridge\'s params_glob')
        return name

    def get_param(self, args: dict) -> dict:
        name = self._param_name(args)
        if self.master.hasParam(name):
            return {'value': json.dumps(self.master.getParam(name))}
        default = args.get('default', '')
        return {'value': default if isinstance(default, str) and default else 'null'}

    def _writable(self, name: str, doing: str) -> str:
        if self.config.read_only(name):
            raise RosapiError(f'{doing} {name}: read-only through the bridge (the arm\'s '
                              f'limits and safety settings; ~read_only_params: '
                              f'{", ".join(self.config.read_only_params)})')
        return name

    def set_param(self, args: dict) -> dict:
        name = self._writable(self._param_name(args), 'set_param')
        try:
            value = json.loads(_text(args, 'value'))
        except ValueError as err:
            raise RosapiError(f'set_param {name}: value is not JSON text: {err}') from err
        if value is None:
            raise RosapiError(f'set_param {name}: null cannot be stored on the parameter server')
        self.master.setParam(name, value)
        return {}

    def has_param(self, args: dict) -> dict:
        return {'exists': bool(self.master.hasParam(self._param_name(args)))}

    def delete_param(self, args: dict) -> dict:
        name = self._writable(self._param_name(args), 'delete_param')
        if self.master.hasParam(name):
            self.master.deleteParam(name)
        return {}

    def get_param_names(self, args: dict) -> dict:
        return {'names': sorted(n for n in self.master.getParamNames()
                                if self.config.params.allows(n))}

    def get_time(self, args: dict) -> dict:
        now = rospy.get_rostime()          # simulated time when /use_sim_time is set
        return {'time': {'secs': int(now.secs), 'nsecs': int(now.nsecs)}}


def _text(args: dict, key: str) -> str:
    value = args.get(key)
    if not isinstance(value, str) or not value:
        raise RosapiError(f'expected a non-empty string {key!r}, got {value!r}')
    return value
