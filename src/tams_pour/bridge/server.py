"""The WebSocket transport of the bridge (tornado, from Debian).

Each connection gets a :class:`tams_pour.bridge.session.Session` and one writer coroutine
that sends the session's frames one at a time, awaiting each write: a client that does not read
stops its writer, and its backlog stays in the session's bounded queues instead of tornado's
unbounded output buffer. Frames larger than ``max_message_size`` close the connection
(WebSocket code 1009); pings every ``ping_interval`` s close a connection whose peer is gone.
The number of clients is published, latched, on ``/client_count`` (std_msgs/Int32), as
rosbridge_suite does. A WebSocket whose Origin header is not one of ``allowed_origins`` (the
page's own) is closed at once with code 1008 and the reason: a page of any other site open in
the robot PC's browser cannot drive the arm through the loopback address.
"""
from __future__ import annotations

import itertools
from concurrent.futures import ThreadPoolExecutor

import rospy
import tornado.ioloop
import tornado.locks
import tornado.web
import tornado.websocket
from std_msgs.msg import Int32

from .client_services import ClientServices
from .config import BridgeConfig
from .graph import ServiceTypes, TopicPublishers, TopicSubscribers
from .rosapi import Rosapi
from .session import BridgeContext, Session, message_class

__all__ = ['BridgeServer']


class BridgeSocket(tornado.websocket.WebSocketHandler):
    """One client connection: frames in to the session, the session's frames out."""

    def initialize(self, server: BridgeServer) -> None:
        self.server = server
        self.session: Session | None = None
        self._wake = tornado.locks.Event()

    def check_origin(self, origin: str) -> bool:
        # judged in open(), where the refusal can close with its reason (a 403 here would
        # reach a browser's script as a bare failed handshake)
        return True

    def open(self, *args: str, **kwargs: str) -> None:
        refusal = self.server.config.origin_refusal(self.request.headers.get('Origin'))
        if refusal:
            rospy.logwarn('bridge: %s refused: %s', self.request.remote_ip, refusal)
            self.close(1008, refusal[:120])      # policy violation; a close reason <= 123 bytes
            return
        name = f'{self.request.remote_ip}#{next(self.server.numbers)}'
        self.session = Session(self.server.context, name, self._wake.set)
        self.server.opened(self.session)
        tornado.ioloop.IOLoop.current().spawn_callback(self._writer)

    def on_message(self, message: str | bytes) -> None:
        if self.session is not None:
            try:
                self.session.receive(message)     # answers bad requests itself
            except Exception as err:              # a bug must not close the connection
                rospy.logerr('bridge: %s: %r', self.session.name, err)

    def on_close(self) -> None:
        if self.session is not None:
            self.server.closed(self.session)
        self._wake.set()

    async def _writer(self) -> None:
        session = self.session
        assert session is not None
        while not session.closed:
            frame = session.next_frame()
            if frame is None:
                self._wake.clear()
                await self._wake.wait()
                continue
            try:
                await self.write_message(frame)
            except tornado.websocket.WebSocketClosedError:
                return


class BridgeServer:
    """The bridge: listens on ``config.address:config.port`` until :meth:`stop`."""

    def __init__(self, config: BridgeConfig) -> None:
        self.config = config
        self.loop = tornado.ioloop.IOLoop.current()
        name = rospy.get_name()
        self.context = BridgeContext(
            config, self.loop, ThreadPoolExecutor(config.service_threads, 'bridge-call'),
            TopicSubscribers(self.loop, config.linger),
            TopicPublishers(self.loop, config.linger, name), ServiceTypes(),
            Rosapi(config, name),
            ClientServices(self.loop, config.client_call_timeout, name, message_class),
            rospy.logwarn)
        self.numbers = itertools.count(1)
        self.count_pub = rospy.Publisher('/client_count', Int32, queue_size=1, latch=True)
        self.count_pub.publish(Int32(0))
        self.app = tornado.web.Application(
            [(r'/.*', BridgeSocket, {'server': self})],
            websocket_max_message_size=config.max_message_size,
            websocket_ping_interval=config.ping_interval,
            websocket_ping_timeout=3 * config.ping_interval)
        self.http = self.app.listen(config.port, config.address,
                                    max_buffer_size=config.max_message_size + 2 ** 16)

    def opened(self, session: Session) -> None:
        self.context.sessions.add(session)
        self.count_pub.publish(Int32(len(self.context.sessions)))

    def closed(self, session: Session) -> None:
        session.close()
        self.context.sessions.discard(session)
        self.count_pub.publish(Int32(len(self.context.sessions)))

    def stop(self) -> None:
        self.http.stop()
        for session in list(self.context.sessions):
            session.close()
        self.context.client_services.close()
        self.context.subscribers.close()
        self.context.publishers.close()
        self.context.executor.shutdown(wait=False, cancel_futures=True)
