"""A bare rosbridge v2 client on tornado's WebSocket client, for the bridge's protocol tests.

roslibpy is the real client of the functional tests; this one sends exactly the bytes a test
wants (malformed JSON, hostile requests) and runs hundreds of connections in one asyncio loop.
"""
import asyncio
import json
import os
import xmlrpc.client

import rosgraph
import rosnode
from tornado.websocket import websocket_connect

URL = 'ws://127.0.0.1:9090'


class Client:
    def __init__(self, connection):
        self.connection = connection
        self.frames = []                 # every frame received
        self.unread = []                 # received, not yet returned

    @classmethod
    async def connect(cls, url=URL, timeout=10.0):
        return cls(await asyncio.wait_for(websocket_connect(url), timeout))

    def send(self, message):
        text = message if isinstance(message, str) else json.dumps(message)
        return self.connection.write_message(text)

    async def receive(self, timeout=10.0):
        """The next frame as JSON (None: the server closed the connection)."""
        if self.unread:
            return self.unread.pop(0)
        text = await asyncio.wait_for(self.connection.read_message(), timeout)
        if text is None:
            return None
        frame = json.loads(text)
        self.frames.append(frame)
        return frame

    async def until(self, predicate, timeout=10.0):
        """The first frame that satisfies ``predicate``, also from those skipped before; the
        others stay unread for the next call."""
        for i, frame in enumerate(self.unread):
            if predicate(frame):
                return self.unread.pop(i)
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout
        skipped = []
        try:
            while True:
                text = await asyncio.wait_for(self.connection.read_message(),
                                              max(0.01, deadline - loop.time()))
                if text is None:
                    raise ConnectionError('the bridge closed the connection')
                frame = json.loads(text)
                self.frames.append(frame)
                if predicate(frame):
                    return frame
                skipped.append(frame)
        finally:
            self.unread.extend(skipped)

    async def call(self, service, args, rid, timeout=30.0):
        self.send({'op': 'call_service', 'service': service, 'args': args, 'id': rid})
        return await self.until(lambda f: f.get('op') == 'service_response'
                                and f.get('id') == rid, timeout)

    def close(self):
        self.connection.close()


def run(coroutine):
    return asyncio.run(coroutine)


def bridge_pid(node='/bridge'):
    uri = rosnode.get_api_uri(rosgraph.Master("/test_bridge"), node)
    code, _, pid = xmlrpc.client.ServerProxy(uri).getPid('/test_bridge')
    assert code == 1
    return int(pid)


def resident_kib(pid):
    with open(f'/proc/{pid}/status') as f:
        return next(int(line.split()[1]) for line in f if line.startswith('VmRSS:'))


def alive(pid):
    return os.path.exists(f'/proc/{pid}')
