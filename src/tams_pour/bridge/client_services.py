"""ROS services that bridge clients serve: rosbridge v2's ``advertise_service``,
``service_response`` and ``unadvertise_service`` (roslibjs's and roslibpy's
``Service.advertise``).

A client advertises a service by name and type; the bridge registers a rospy service of that
name and, for each ROS call, sends the client ``call_service`` with an id
(``service_request:<name>:<n>``) and the request as ``args``, then waits (in rospy's thread
for that caller) for the client's ``service_response`` with the same id. ``values`` fill the
response; ``result: false`` fails the ROS call with the client's values as the reason.

Where rosbridge_suite leaves a ROS caller waiting or lets a client take a name over, this
module answers:

- a call the client does not answer within ``timeout`` s fails with that reason (rosbridge's
  ROS 1 handler waits forever);
- the client unadvertising the service, or going away, fails its calls in progress at once
  and retires the rospy service;
- a name another ROS node already serves is refused, naming the node (rosbridge_suite
  advertises over it, and the master then routes the real server's callers to the browser);
  a second advertisement by the same client replaces its first, as in rosbridge_suite, and
  one by another client of this bridge is refused, naming the owner.

Everything but :meth:`ClientServices._handle` (rospy's threads) runs on the event loop.
"""
from __future__ import annotations

import itertools
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import rosgraph
import rospy

from .conversion import ConversionError, message_to_json, populate
from .graph import GraphError, Loop

__all__ = ['ClientServices', 'Provider']


class Provider(Protocol):
    """A client's end of its advertised services (a :class:`Session`)."""

    name: str

    def send(self, message: dict) -> None: ...


@dataclass
class _Call:
    """One ROS call waiting for the client's answer."""

    done: threading.Event = field(default_factory=threading.Event)
    response: Any = None
    error: str = ''

    def fail(self, reason: str) -> None:
        self.error = reason
        self.done.set()


@dataclass
class _Advertised:
    name: str
    service_class: Any
    owner: Provider
    handle: Any = None                    # the rospy.Service
    calls: dict[str, _Call] = field(default_factory=dict)
    numbers: Any = field(default_factory=lambda: itertools.count(1))


class ClientServices:
    """Service name -> the client serving it (see the module docstring).

    Parameters
    ----------
    loop : the bridge's event loop (frames to a client are queued on it).
    timeout : s a ROS call waits for the client's ``service_response``.
    caller_id : the bridge node's name (for the master's lookups).
    message_class : ``pkg/Type`` -> genpy class, for nested fields of a response.
    """

    def __init__(self, loop: Loop, timeout: float, caller_id: str,
                 message_class: Callable[[Any], Any]) -> None:
        self.loop = loop
        self.timeout = timeout
        self.master = rosgraph.Master(caller_id)
        self.message_class = message_class
        self._lock = threading.Lock()
        self._services: dict[str, _Advertised] = {}

    def advertise(self, name: str, service_class: Any, owner: Provider) -> None:
        with self._lock:
            mine = self._services.get(name)
        if mine is not None and mine.owner is not owner:
            raise GraphError(f'{name} is already served by another client of this bridge '
                             f'({mine.owner.name})')
        if mine is None:
            self._refuse_if_served(name)
        else:                              # the same client again: the new one replaces it
            self._retire(mine, f'{name} was advertised again by its client')
        advertised = _Advertised(name, service_class, owner)
        advertised.handle = rospy.Service(name, service_class,
                                          lambda request: self._handle(advertised, request))
        with self._lock:
            self._services[name] = advertised

    def _refuse_if_served(self, name: str) -> None:
        try:
            self.master.lookupService(name)
        except rosgraph.MasterError:
            return                                            # nobody serves it: free
        except OSError as err:
            raise GraphError(f'cannot ask the master who serves {name}: {err}') from err
        providers = [nodes for service, nodes in self.master.getSystemState()[2]
                     if service == name]
        who = ', '.join(providers[0]) if providers else 'another node'
        raise GraphError(f'{name} is already served by {who}: a client may advertise only a '
                         f'service nobody serves')

    def unadvertise(self, name: str, owner: Provider) -> None:
        with self._lock:
            advertised = self._services.get(name)
        if advertised is None or advertised.owner is not owner:
            raise GraphError(f'{name} is not advertised by this client')
        self._retire(advertised, f'{name} was unadvertised by its client')

    def respond(self, name: str, rid: Any, values: Any, result: Any, owner: Provider) -> None:
        """The client's ``service_response``: the waiting ROS call gets its answer."""
        with self._lock:
            advertised = self._services.get(name)
            call = (advertised.calls.pop(rid, None)
                    if advertised is not None and advertised.owner is owner else None)
        if advertised is None or advertised.owner is not owner:
            raise GraphError(f'{name} is not advertised by this client')
        if call is None:
            raise GraphError(f'no call {rid!r} of {name} is waiting for an answer (answered '
                             f'already, or after the {self.timeout:g} s the bridge waits)')
        if result is not True:
            call.fail(f'the bridge client serving {name} failed the call (result {result!r}): '
                      f'{values!r}')
            return
        response = advertised.service_class._response_class()
        try:
            if values not in (None, {}):
                if not isinstance(values, dict):
                    raise ConversionError(f'expected "values" as an object, got {values!r}')
                populate(response, values, self.message_class)
        except ConversionError as err:
            call.fail(f'the bridge client serving {name} answered a bad response: {err}')
            raise
        call.response = response
        call.done.set()

    def drop(self, owner: Provider) -> None:
        """The client went away: its services leave the graph, their callers are told."""
        with self._lock:
            gone = [s for s in self._services.values() if s.owner is owner]
        for advertised in gone:
            self._retire(advertised, f'the bridge client serving {advertised.name} went away')

    def close(self) -> None:
        with self._lock:
            every = list(self._services.values())
        for advertised in every:
            self._retire(advertised, 'the bridge is shutting down')

    def _retire(self, advertised: _Advertised, reason: str) -> None:
        with self._lock:
            if self._services.get(advertised.name) is advertised:
                del self._services[advertised.name]
            calls, advertised.calls = advertised.calls, {}
        advertised.handle.shutdown(reason)
        for call in calls.values():
            call.fail(f'{reason} with the call in progress')

    def _handle(self, advertised: _Advertised, request: Any) -> Any:
        """A ROS caller's request (rospy's thread): to the client, and wait for its answer."""
        call = _Call()
        with self._lock:
            if self._services.get(advertised.name) is not advertised:
                raise rospy.ServiceException(f'{advertised.name} is no longer served')
            rid = f'service_request:{advertised.name}:{next(advertised.numbers)}'
            advertised.calls[rid] = call
        frame = {'op': 'call_service', 'id': rid, 'service': advertised.name,
                 'args': message_to_json(request)}
        self.loop.add_callback(advertised.owner.send, frame)
        if not call.done.wait(self.timeout):
            with self._lock:
                advertised.calls.pop(rid, None)
            if not call.done.is_set():
                raise rospy.ServiceException(
                    f'the bridge client serving {advertised.name} ({advertised.owner.name}) '
                    f'did not answer {rid} within {self.timeout:g} s')
        if call.error:
            raise rospy.ServiceException(call.error)
        return call.response
