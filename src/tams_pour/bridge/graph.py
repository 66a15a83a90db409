"""The bridge's side of the ROS graph: rospy publishers, subscribers and service proxies that
all clients share.

One rospy subscriber per topic serves every client subscribed to it: a message is encoded to
its rosbridge ``publish`` frame once, in rospy's thread, and handed to the event loop, which
queues it for each subscribed client (:meth:`tams_pour.bridge.session.Session.deliver`). One
rospy publisher per topic serves every client that advertised it. Both outlive their last
client by ``linger`` seconds, so a storm of page refreshes does not register and unregister
them with the master hundreds of times.

A new publisher's first messages wait (at most :data:`CONNECT_WAIT` s) until the subscribers
the master knows of have connected: rospy drops what is published before, and roslibjs's
ActionClient publishes its goal right after advertising the goal topic.

Everything here runs on the event loop's thread except the rospy callbacks and
:class:`ServiceTypes` lookups (the caller runs those on its thread pool).
"""
from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

import rosgraph
import rospy
import rosservice

from .conversion import message_to_json

__all__ = ['Loop', 'Subscriber', 'TopicSubscribers', 'TopicPublishers', 'ServiceTypes',
           'GraphError', 'CONNECT_WAIT']

CONNECT_WAIT = 2.0          # s a new publisher waits for its known subscribers to connect


class GraphError(ValueError):
    """A topic or service request the ROS graph cannot serve (type mismatch, unknown type)."""


class Loop(Protocol):
    """The part of tornado's IOLoop used here (add_callback is the thread-safe one)."""

    def add_callback(self, callback: Callable, *args: Any) -> None: ...

    def call_later(self, delay: float, callback: Callable, *args: Any) -> object: ...

    def remove_timeout(self, timeout: object) -> None: ...


class Subscriber(Protocol):
    """A client's end of a subscription (a :class:`Session`)."""

    def deliver(self, topic: str, frame: str) -> None: ...


class _Shared:
    """A rospy publisher or subscriber with the clients using it and its linger timer."""

    def __init__(self, handle: Any, message_class: Any) -> None:
        self.handle = handle
        self.message_class = message_class
        self.users: set = set()
        self.linger: object | None = None


class _SharedTopics:
    """Topic -> a shared rospy handle, retired ``linger`` s after its last client left."""

    def __init__(self, loop: Loop, linger: float) -> None:
        self.loop = loop
        self.linger = linger
        self.topics: dict[str, Any] = {}

    def _use(self, shared: _Shared, client: object) -> None:
        if shared.linger is not None:
            self.loop.remove_timeout(shared.linger)
            shared.linger = None
        shared.users.add(client)

    def remove(self, topic: str, client: object) -> None:
        shared = self.topics.get(topic)
        if shared is None:
            return
        shared.users.discard(client)
        if not shared.users and shared.linger is None:
            shared.linger = self.loop.call_later(self.linger, self._retire, topic)

    def message_class(self, topic: str) -> Any:
        shared = self.topics.get(topic)
        return shared.message_class if shared else None

    def _retire(self, topic: str) -> None:
        """The linger timer: unregister the handle if no client came back meanwhile."""
        shared = self.topics.get(topic)
        if shared is not None and not shared.users:
            shared.handle.unregister()
            del self.topics[topic]

    def close(self) -> None:
        for shared in self.topics.values():
            shared.handle.unregister()
        self.topics.clear()


class TopicSubscribers(_SharedTopics):
    """rospy subscribers shared by all clients (see the module docstring)."""

    def __init__(self, loop: Loop, linger: float) -> None:
        super().__init__(loop, linger)
        self._latched: dict[str, str] = {}       # topic -> last frame from a latched publisher
        self._lock = threading.Lock()            # _latched is written from rospy's threads

    def add(self, topic: str, message_class: Any, client: Subscriber) -> None:
        shared = self.topics.get(topic)
        if shared is not None and shared.message_class is not message_class:
            raise GraphError(f'{topic} is subscribed as {shared.message_class._type}, not '
                             f'{message_class._type}')
        if shared is None:
            handle = rospy.Subscriber(topic, message_class, self._on_message, topic,
                                      queue_size=100)
            shared = self.topics[topic] = _Shared(handle, message_class)
        self._use(shared, client)
        with self._lock:
            latched = self._latched.get(topic)
        if latched is not None:
            client.deliver(topic, latched)

    def _retire(self, topic: str) -> None:
        super()._retire(topic)
        if topic not in self.topics:
            with self._lock:
                self._latched.pop(topic, None)

    def _on_message(self, message: Any, topic: str) -> None:
        """rospy's thread: encode once, fan out on the loop."""
        frame = json.dumps({'op': 'publish', 'topic': topic, 'msg': message_to_json(message)},
                           allow_nan=False)
        header = getattr(message, '_connection_header', None) or {}
        if header.get('latching') == '1':
            with self._lock:
                self._latched[topic] = frame
        self.loop.add_callback(self._fan_out, topic, frame)

    def _fan_out(self, topic: str, frame: str) -> None:
        shared = self.topics.get(topic)
        for client in list(shared.users if shared else ()):
            client.deliver(topic, frame)


class _Publisher(_Shared):
    def __init__(self, handle: rospy.Publisher, message_class: Any, expected: int) -> None:
        super().__init__(handle, message_class)
        self.expected = expected                 # subscribers on the master at advertise time
        self.created = time.monotonic()
        self.waiting: list = []                  # messages held until they are connected
        self.retry: object | None = None

    def ready(self) -> bool:
        return (self.handle.get_num_connections() >= self.expected
                or time.monotonic() - self.created > CONNECT_WAIT)


class TopicPublishers(_SharedTopics):
    """rospy publishers shared by all clients (see the module docstring)."""

    def __init__(self, loop: Loop, linger: float, caller_id: str) -> None:
        super().__init__(loop, linger)
        self.master = rosgraph.Master(caller_id)

    def add(self, topic: str, message_class: Any, client: object, latch: bool,
            queue_size: int) -> None:
        shared = self.topics.get(topic)
        if shared is not None and shared.message_class is not message_class:
            raise GraphError(f'{topic} is advertised as {shared.message_class._type}, not '
                             f'{message_class._type}')
        if shared is None:
            handle = rospy.Publisher(topic, message_class, latch=latch,
                                     queue_size=max(1, queue_size))
            shared = self.topics[topic] = _Publisher(handle, message_class,
                                                     self._subscribers_of(topic))
        self._use(shared, client)

    def publish(self, topic: str, message: Any) -> None:
        shared = self.topics[topic]
        if shared.waiting or not shared.ready():
            shared.waiting.append(message)
            if shared.retry is None:
                shared.retry = self.loop.call_later(0.02, self._flush, topic)
            return
        shared.handle.publish(message)

    def _flush(self, topic: str) -> None:
        shared = self.topics.get(topic)
        if shared is None:
            return
        shared.retry = None
        if not shared.ready():
            shared.retry = self.loop.call_later(0.02, self._flush, topic)
            return
        waiting, shared.waiting = shared.waiting, []
        for message in waiting:
            shared.handle.publish(message)

    def _retire(self, topic: str) -> None:
        shared = self.topics.get(topic)
        if shared is not None and not shared.users and shared.waiting:
            # still connecting: retire after the flush
            shared.linger = self.loop.call_later(CONNECT_WAIT, self._retire, topic)
            return
        super()._retire(topic)

    def _subscribers_of(self, topic: str) -> int:
        try:
            _, subscribers, _ = self.master.getSystemState()
        except (OSError, rosgraph.MasterException):
            return 0
        return next((len(nodes) for name, nodes in subscribers if name == topic), 0)


class ServiceTypes:
    """Service name -> service class, asked of the service itself once (thread-safe; blocking:
    call from a worker thread)."""

    def __init__(self) -> None:
        self._known: dict[str, Any] = {}
        self._lock = threading.Lock()

    def lookup(self, name: str) -> Any:
        with self._lock:
            known = self._known.get(name)
        if known is not None:
            return known
        try:
            service_class = rosservice.get_service_class_by_name(name)
        except rosservice.ROSServiceException as err:
            raise GraphError(f'service {name}: {err}') from err
        except (OSError, rosgraph.MasterException) as err:
            raise GraphError(f'service {name}: cannot reach it or the master: {err}') from err
        with self._lock:
            self._known[name] = service_class
        return service_class

    def forget(self, name: str) -> None:
        """After a failed call: the service may come back with another type."""
        with self._lock:
            self._known.pop(name, None)
