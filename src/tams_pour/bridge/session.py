"""One client's rosbridge v2 session: the protocol's operations, without the transport.

:class:`Session` takes the client's text frames (:meth:`Session.receive`) and hands out the
frames to send (:meth:`Session.next_frame`); the WebSocket handler of
:mod:`tams_pour.bridge.server` moves them. Operations (rosbridge v2 protocol): ``advertise``,
``unadvertise``, ``publish``, ``subscribe`` (``throttle_rate`` ms, ``queue_length``),
``unsubscribe``, ``call_service`` (``args`` as an object or a list of the request's fields in
order), ``set_level``, and for services the client serves ``advertise_service``,
``service_response``, ``unadvertise_service`` (:mod:`tams_pour.bridge.client_services`); the
bridge sends ``publish``, ``service_response``, ``status``, and ``call_service`` to a client
serving a service.

Robustness, each against a failure rosbridge_suite's users report:

- every request that fails is answered with a ``status`` message carrying the request's id and
  the reason, and a failed ``call_service`` also with ``service_response`` ``result: false``
  (roslibjs's failure callback), so no caller waits for nothing; the session goes on;
- outgoing messages wait in bounded queues, one per subscription (``queue_length``, default
  ``default_queue_length``), oldest dropped first, so a slow client on a high-rate topic costs
  a bounded amount of memory (rosbridge_suite #192);
- ROS service calls run on a shared thread pool, at most ``max_pending_calls`` per client, so a
  slow service or a busy client blocks neither the event loop nor the others (#403, #425, #249);
- incoming operations are rate limited per client (a token bucket of ``max_rate`` per second,
  ``rate_burst`` deep).
"""
from __future__ import annotations

import json
import time
from collections import deque
from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass, field
from typing import Any

import roslib.message
import rospy

from .client_services import ClientServices
from .config import BridgeConfig
from .conversion import ConversionError, json_to_message, message_to_json, populate
from .graph import GraphError, Loop, ServiceTypes, TopicPublishers, TopicSubscribers
from .rosapi import ROSAPI_PREFIX, Rosapi, RosapiError

__all__ = ['BridgeContext', 'Session', 'RequestError', 'message_class', 'service_class']

LEVELS = {'info': 0, 'warning': 1, 'error': 2, 'none': 3}
CONTROL_QUEUE = 10000          # responses and status messages kept for a client not reading


class RequestError(ValueError):
    """A client's request that cannot be served: the reason goes back in a status message."""


def _genpy_class(type_name: Any, kind: str, lookup: Callable[[str], Any]) -> Any:
    """The genpy class of the ``kind`` ('message' or 'service') ``pkg/Type``, also written
    ``pkg/msg/Type`` or ``pkg/srv/Type`` (as ROS 2 clients write it)."""
    if not isinstance(type_name, str) or type_name.count('/') not in (1, 2):
        raise RequestError(f'expected a {kind} type "package/Type", got {type_name!r}')
    try:
        found = lookup(type_name.replace('/msg/', '/').replace('/srv/', '/'))
    except (ValueError, ImportError, AttributeError, TypeError):
        found = None
    if found is None:
        raise RequestError(f'unknown {kind} type {type_name!r} (is its package built and '
                           f'sourced?)')
    return found


def message_class(type_name: Any) -> Any:
    """The genpy class of the message ``pkg/Type``."""
    return _genpy_class(type_name, 'message', roslib.message.get_message_class)


def service_class(type_name: Any) -> Any:
    """The genpy class of the service ``pkg/Type``."""
    return _genpy_class(type_name, 'service', roslib.message.get_service_class)


@dataclass
class BridgeContext:
    """What all sessions share: settings, the ROS side, the loop and the worker threads."""

    config: BridgeConfig
    loop: Loop
    executor: Executor
    subscribers: TopicSubscribers
    publishers: TopicPublishers
    service_types: ServiceTypes
    rosapi: Rosapi
    client_services: ClientServices
    log: Callable[[str], None] = print
    sessions: set = field(default_factory=set)


@dataclass
class _Subscription:
    """A client's subscription to one topic (all its subscribe ids for that topic together)."""

    ids: dict[Any, tuple[int, int]]            # subscribe id -> (throttle ms, queue length)
    queue: deque
    last_sent: float = 0.0
    held: str | None = None                    # newest frame waiting for the throttle period
    flush: object | None = None
    dropped: int = 0

    @property
    def throttle(self) -> float:
        return min(t for t, _ in self.ids.values()) / 1000.0

    def resize(self) -> None:
        length = max(n for _, n in self.ids.values())
        if length != self.queue.maxlen:
            self.queue = deque(self.queue, maxlen=length)


class Session:
    """The protocol state of one connected client (see the module docstring)."""

    def __init__(self, context: BridgeContext, name: str, wake: Callable[[], None]) -> None:
        self.context = context
        self.config = context.config
        self.name = name                         # for logs: the peer's address and a number
        self.wake = wake                         # tells the transport a frame is waiting
        self.control: deque[str] = deque(maxlen=CONTROL_QUEUE)
        self.subscriptions: dict[str, _Subscription] = {}
        self._order: deque[str] = deque()        # round robin over subscriptions with frames
        self.advertised: set[str] = set()
        self.pending_calls = 0
        self.level = LEVELS['error']
        self.closed = False
        self._tokens = float(self.config.rate_burst)
        self._token_time = time.monotonic()
        self.operations: dict[str, Callable[[dict], None]] = {
            'advertise': self.advertise, 'unadvertise': self.unadvertise,
            'publish': self.publish, 'subscribe': self.subscribe,
            'unsubscribe': self.unsubscribe, 'call_service': self.call_service,
            'set_level': self.set_level, 'advertise_service': self.advertise_service,
            'unadvertise_service': self.unadvertise_service,
            'service_response': self.service_response}

    # -- in ----------------------------------------------------------------------------------

    def receive(self, text: str | bytes) -> None:
        """One frame from the client; never raises (a bad frame is answered with a status)."""
        if self.closed:
            return
        if isinstance(text, bytes):
            self.status('error', 'binary frames are not supported (send JSON text; '
                                 'compression "none")')
            return
        try:
            request = json.loads(text)
        except (ValueError, RecursionError) as err:     # RecursionError: nested too deep
            self.status('error', f'malformed JSON ({err}): {_preview(text)}')
            return
        if not isinstance(request, dict):
            self.status('error', f'expected a JSON object with "op", got {_preview(text)}')
            return
        op, rid = request.get('op'), request.get('id')
        if not self._take_token():
            self._refuse(request, f'{op}: refused, more than {self.config.max_rate:g} '
                                  f'operations per second', 'refused: the client sends too fast')
            return
        handler = self.operations.get(op) if isinstance(op, str) else None
        if handler is None:
            self.status('error', f'unknown or unsupported op {op!r} (this bridge serves '
                                 f'{", ".join(sorted(self.operations))})', rid)
            return
        try:
            handler(request)
        except (RequestError, ConversionError, GraphError, rospy.ROSException) as err:
            self._refuse(request, f'{op}: {err}', str(err))
        except Exception as err:                 # a hostile request must not end the session
            self.context.log(f'bridge: {self.name}: {op} failed: {err!r}')
            self._refuse(request, f'{op}: internal error: {err!r}', f'internal error: {err!r}')

    def _refuse(self, request: dict, text: str, reason: str) -> None:
        """A request that failed: a status with its id and ``text``; a call also gets its
        failed ``service_response`` with ``reason`` (roslibjs's failure callback)."""
        self.status('error', text, request.get('id'))
        if request.get('op') == 'call_service':
            self._service_failed(request, reason)

    def _take_token(self) -> bool:
        now = time.monotonic()
        self._tokens = min(float(self.config.rate_burst),
                           self._tokens + (now - self._token_time) * self.config.max_rate)
        self._token_time = now
        if self._tokens < 1.0:
            return False
        self._tokens -= 1.0
        return True

    # -- topics ------------------------------------------------------------------------------

    def _topic(self, request: dict, whitelist_name: str = 'topics') -> str:
        topic = request.get('topic')
        if not isinstance(topic, str) or not topic.startswith('/') or len(topic) < 2:
            raise RequestError(f'expected "topic" as an absolute name, got {topic!r}')
        if not getattr(self.config, whitelist_name).allows(topic):
            raise RequestError(f'topic {topic} is not in the bridge\'s topics_glob')
        return topic

    def advertise(self, request: dict) -> None:
        topic = self._topic(request)
        cls = message_class(request.get('type'))
        latch = bool(request.get('latch', False))
        queue_size = _int(request, 'queue_size', 100, 1, self.config.max_queue_length)
        self.context.publishers.add(topic, cls, self, latch, queue_size)
        self.advertised.add(topic)

    def unadvertise(self, request: dict) -> None:
        topic = self._topic(request)
        if topic not in self.advertised:
            raise RequestError(f'{topic} is not advertised by this client')
        self.advertised.discard(topic)
        self.context.publishers.remove(topic, self)

    def publish(self, request: dict) -> None:
        topic = self._topic(request)
        publishers = self.context.publishers
        if topic not in self.advertised:        # rosbridge_suite advertises implicitly
            cls = publishers.message_class(topic) or self.context.subscribers.message_class(topic)
            if cls is None:
                if 'type' not in request:
                    raise RequestError(f'{topic} is not advertised: advertise it with its type '
                                       f'first')
                cls = message_class(request['type'])
            publishers.add(topic, cls, self, bool(request.get('latch', False)), 100)
            self.advertised.add(topic)
        cls = publishers.message_class(topic)
        assert cls is not None
        message = json_to_message(request.get('msg', {}), cls, message_class)
        publishers.publish(topic, message)

    def subscribe(self, request: dict) -> None:
        topic = self._topic(request)
        given = request.get('type')
        cls = (message_class(given) if given else self.context.subscribers.message_class(topic)
               or self._type_from_master(topic))
        throttle = _int(request, 'throttle_rate', 0, 0, 3_600_000)
        length = _int(request, 'queue_length', 0, 0, self.config.max_queue_length)
        if request.get('compression', 'none') not in ('none', None):
            self.status('warning', f'subscribe {topic}: compression '
                                   f'{request.get("compression")!r} is not supported, sending '
                                   f'plain JSON', request.get('id'))
        sub = self.subscriptions.get(topic)
        if sub is not None and self.context.subscribers.message_class(topic) is not cls:
            raise RequestError(f'{topic} is subscribed as '
                               f'{self.context.subscribers.message_class(topic)._type}')
        fresh = sub is None
        if sub is None:
            sub = self.subscriptions[topic] = _Subscription({}, deque())
        sub.ids[request.get('id')] = (throttle, length or self.config.default_queue_length)
        sub.resize()
        if fresh:                # after the entry exists: a latched message is delivered now
            try:
                self.context.subscribers.add(topic, cls, self)   # raises on a type mismatch
            except GraphError:
                del self.subscriptions[topic]
                raise

    def _type_from_master(self, topic: str) -> Any:
        import rostopic
        name, _, _ = rostopic.get_topic_type(topic, blocking=False)
        if not name:
            raise RequestError(f'cannot infer the type of {topic}: it is not advertised yet; '
                               f'give "type"')
        return message_class(name)

    def unsubscribe(self, request: dict) -> None:
        topic = self._topic(request)
        sub = self.subscriptions.get(topic)
        if sub is None:
            raise RequestError(f'{topic} is not subscribed by this client')
        rid = request.get('id')
        if rid is not None and rid in sub.ids and len(sub.ids) > 1:
            del sub.ids[rid]
            sub.resize()
            return
        self._drop_subscription(topic)

    def _drop_subscription(self, topic: str) -> None:
        sub = self.subscriptions.pop(topic)
        if sub.flush is not None:
            self.context.loop.remove_timeout(sub.flush)
        self.context.subscribers.remove(topic, self)

    def deliver(self, topic: str, frame: str) -> None:
        """A message for this client (event loop thread): queued, throttled, or dropped."""
        sub = self.subscriptions.get(topic)
        if sub is None or self.closed:
            return
        throttle = sub.throttle
        now = time.monotonic()
        if throttle > 0 and now - sub.last_sent < throttle:
            sub.held = frame                     # newest kept; sent when the period is over
            if sub.flush is None:
                sub.flush = self.context.loop.call_later(
                    sub.last_sent + throttle - now, self._flush_held, topic)
            return
        if sub.flush is not None:                # the period ended before its timer: this
            self.context.loop.remove_timeout(sub.flush)   # newer frame replaces the held one
            sub.flush, sub.held = None, None
        self._enqueue(topic, sub, frame, now)

    def _flush_held(self, topic: str) -> None:
        sub = self.subscriptions.get(topic)
        if sub is None:
            return
        sub.flush = None
        if sub.held is not None:
            frame, sub.held = sub.held, None
            self._enqueue(topic, sub, frame, time.monotonic())

    def _enqueue(self, topic: str, sub: _Subscription, frame: str, now: float) -> None:
        if len(sub.queue) == sub.queue.maxlen:
            sub.dropped += 1                     # deque drops the oldest
        if not sub.queue:
            self._order.append(topic)
        sub.queue.append(frame)
        sub.last_sent = now
        self.wake()

    # -- services ----------------------------------------------------------------------------

    def _service(self, request: dict) -> str:
        service = request.get('service')
        if not isinstance(service, str) or not service.startswith('/') or len(service) < 2:
            raise RequestError(f'expected "service" as an absolute name, got {service!r}')
        if not self.config.services.allows(service):
            raise RequestError(f'service {service} is not in the bridge\'s services_glob')
        return service

    def call_service(self, request: dict) -> None:
        service = self._service(request)
        args = request.get('args', {})
        if args is None:
            args = {}
        if not isinstance(args, (dict, list)):
            raise RequestError(f'expected "args" as an object or a list, got {args!r}')
        if self.pending_calls >= self.config.max_pending_calls:
            raise RequestError(f'{self.pending_calls} calls of this client are still '
                               f'unanswered (at most {self.config.max_pending_calls})')
        self.pending_calls += 1
        work = (self._call_rosapi if service.startswith(ROSAPI_PREFIX) else self._call_ros)
        future = self.context.executor.submit(work, service, args)
        future.add_done_callback(
            lambda done: self.context.loop.add_callback(self._answer, request, done))

    def _call_rosapi(self, service: str, args: dict | list) -> dict:
        if not isinstance(args, dict):
            raise RosapiError(f'{service}: expected "args" as an object')
        return self.context.rosapi.call(service, args)

    def _call_ros(self, service: str, args: dict | list) -> dict:
        service_class = self.context.service_types.lookup(service)
        request_class = service_class._request_class
        if isinstance(args, list):
            if len(args) > len(request_class.__slots__):
                raise ConversionError(f'{len(args)} arguments for {request_class._type}, which '
                                      f'has {len(request_class.__slots__)} fields')
            args = dict(zip(request_class.__slots__, args))
        ros_request = request_class()
        populate(ros_request, args, message_class)
        proxy = rospy.ServiceProxy(service, service_class)
        try:
            response = proxy.call(ros_request)
        except rospy.ServiceException as err:
            self.context.service_types.forget(service)
            raise GraphError(str(err)) from err
        finally:
            proxy.close()
        return message_to_json(response)

    def _answer(self, request: dict, done: Any) -> None:
        self.pending_calls -= 1
        if self.closed:
            return
        try:
            values = done.result()
        except (RosapiError, ConversionError, GraphError, rospy.ROSException) as err:
            self._refuse(request, f'call_service {request["service"]}: {err}', str(err))
            return
        except Exception as err:
            self.context.log(f'bridge: {self.name}: {request["service"]} failed: {err!r}')
            self._service_failed(request, f'internal error: {err!r}')
            return
        self._send({'op': 'service_response', 'id': request.get('id'),
                    'service': request['service'], 'values': values, 'result': True})

    def _service_failed(self, request: dict, reason: str) -> None:
        self._send({'op': 'service_response', 'id': request.get('id'),
                    'service': request.get('service'), 'values': reason, 'result': False})

    # -- services the client serves ----------------------------------------------------------

    def advertise_service(self, request: dict) -> None:
        service = self._service(request)
        self.context.client_services.advertise(service, service_class(request.get('type')),
                                               self)

    def unadvertise_service(self, request: dict) -> None:
        self.context.client_services.unadvertise(self._service(request), self)

    def service_response(self, request: dict) -> None:
        self.context.client_services.respond(self._service(request), request.get('id'),
                                             request.get('values'), request.get('result'),
                                             self)

    # -- status and output -------------------------------------------------------------------

    def set_level(self, request: dict) -> None:
        level = request.get('level')
        if level not in LEVELS:
            raise RequestError(f'expected level one of {sorted(LEVELS)}, got {level!r}')
        self.level = LEVELS[level]

    def status(self, level: str, text: str, rid: Any = None) -> None:
        if LEVELS[level] < self.level:
            return
        message = {'op': 'status', 'level': level, 'msg': text}
        if rid is not None:
            message['id'] = rid
        self._send(message)

    def _send(self, message: dict) -> None:
        self.control.append(json.dumps(message, allow_nan=False, default=str))
        self.wake()

    def send(self, message: dict) -> None:
        """A frame the bridge itself starts (a call of a service this client serves)."""
        if not self.closed:
            self._send(message)

    def next_frame(self) -> str | None:
        """The next frame to send: answers first, then the subscriptions in turn."""
        if self.control:
            return self.control.popleft()
        while self._order:
            topic = self._order.popleft()
            sub = self.subscriptions.get(topic)
            if sub is None or not sub.queue:
                continue
            frame = sub.queue.popleft()
            if sub.queue:
                self._order.append(topic)
            return frame
        return None

    def queued(self) -> int:
        """Frames waiting to be sent (a measure of a slow client's backlog)."""
        return len(self.control) + sum(len(s.queue) for s in self.subscriptions.values())

    def close(self) -> None:
        """The client went away: release its subscriptions and advertisements."""
        if self.closed:
            return
        self.closed = True
        for topic in list(self.subscriptions):
            self._drop_subscription(topic)
        for topic in self.advertised:
            self.context.publishers.remove(topic, self)
        self.advertised.clear()
        self.context.client_services.drop(self)
        self.control.clear()
        self._order.clear()


def _int(request: dict, key: str, default: int, low: int, high: int) -> int:
    value = request.get(key, default)
    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != int(value):
        raise RequestError(f'expected "{key}" as an integer, got {value!r}')
    if not low <= value <= high:
        raise RequestError(f'"{key}" {value} is outside [{low}, {high}]')
    return int(value)


def _preview(text: str) -> str:
    return repr(text[:80] + ('...' if len(text) > 80 else ''))
