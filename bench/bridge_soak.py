"""The bridge's memory behind a client that stops reading a high-rate topic (60 s soak).

    ./env.sh python3 bench/bridge_soak.py [--seconds 60] [--rate 1000]

rosbridge_suite #192: its memory grew without bound behind a slow client. This starts its own
master (port 11411) and bridge (port 9190), publishes a 100-joint JointState (about 4 kB of
JSON) at ``--rate`` Hz and, after 15 s of warm-up, measures the bridge's resident memory every
5 s in two phases of equal length, in this one run: the baseline with one client that reads
everything, then the same plus a client that subscribed and never reads again. It prints both
growth rates, the messages the reading client got per second in each phase (the slow one
must not slow it down) and the ratio of the phases' growth. ``test/bridge.test`` has a 10 s
version.
"""
from __future__ import annotations

import argparse
import asyncio
import json
import os
import subprocess
import threading
import time

MASTER = 'http://127.0.0.1:11411'
URL = 'ws://127.0.0.1:9190'


def resident_mib(pid: int) -> float:
    with open(f'/proc/{pid}/status') as f:
        return next(int(line.split()[1]) for line in f if line.startswith('VmRSS:')) / 1024


async def connect(topic: str):
    from tornado.websocket import websocket_connect
    connection = await asyncio.wait_for(websocket_connect(URL), 10)
    connection.write_message(json.dumps({'op': 'subscribe', 'topic': topic,
                                         'type': 'sensor_msgs/JointState', 'queue_length': 10}))
    return connection


async def phase(pid: int, seconds: float, reader, slow_topic: str | None) -> tuple:
    slow = await connect(slow_topic) if slow_topic else None
    if slow is not None:
        await asyncio.wait_for(slow.read_message(), 10)      # then it never reads again
    loop = asyncio.get_running_loop()
    start, samples, received = loop.time(), [], 0
    next_sample = start
    while loop.time() - start < seconds:
        if await asyncio.wait_for(reader.read_message(), 10) is not None:
            received += 1
        if loop.time() >= next_sample:
            samples.append((loop.time() - start, resident_mib(pid)))
            next_sample += 5
    return samples, received / seconds, slow


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=60.0, help='length of each phase')
    parser.add_argument('--rate', type=float, default=1000.0, help='Hz of the fast topic')
    args = parser.parse_args()
    env = dict(os.environ, ROS_MASTER_URI=MASTER)
    os.environ['ROS_MASTER_URI'] = MASTER
    master = subprocess.Popen(['rosmaster', '--core', '-p', '11411'], env=env,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    bridge = None
    try:
        import rosgraph
        import rospy
        from sensor_msgs.msg import JointState
        while not rosgraph.is_master_online(MASTER):
            time.sleep(0.1)
        bridge = subprocess.Popen(['rosrun', 'tams_pour', 'bridge', '_port:=9190',
                                   '__name:=soak_bridge'], env=env,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        rospy.init_node('bridge_soak', disable_signals=True)
        out = rospy.Publisher('/tams_pour/soak', JointState, queue_size=1000)
        message = JointState(name=[f'joint_{i}' for i in range(100)],
                             position=[i / 100 for i in range(100)])
        stop = threading.Event()

        def publish() -> None:
            period = 1.0 / args.rate
            while not stop.is_set():
                out.publish(message)
                time.sleep(period)
        threading.Thread(target=publish, daemon=True).start()

        async def run() -> tuple:
            for _ in range(100):                             # the bridge takes a moment
                try:
                    reader = await connect('/tams_pour/soak')
                    break
                except OSError:
                    await asyncio.sleep(0.1)
            await asyncio.wait_for(reader.read_message(), 10)
            await phase(bridge.pid, 15, reader, None)        # warm-up: rates settle (not shown)
            base = await phase(bridge.pid, args.seconds, reader, None)
            slow = await phase(bridge.pid, args.seconds, reader, '/tams_pour/soak')
            return base, slow
        (base, base_rate, _), (slow, slow_rate, _) = asyncio.run(run())
        stop.set()
    finally:
        for process in (bridge, master):
            if process is not None:
                process.terminate()
                process.wait(10)

    def growth(samples: list) -> float:
        (t0, m0), (t1, m1) = samples[0], samples[-1]
        return (m1 - m0) / max(t1 - t0, 1e-9) * 60
    print(f'bridge soak: {args.rate:.0f} Hz of 4 kB messages, two phases of {args.seconds:.0f} s')
    for name, samples, rate in (('baseline (one reading client)', base, base_rate),
                                ('plus a client that stopped reading', slow, slow_rate)):
        line = ', '.join(f'{m:.1f}' for _, m in samples)
        print(f'  {name}: RSS MiB every 5 s [{line}], growth {growth(samples):+.2f} MiB/min, '
              f'the reading client got {rate:.0f} messages/s')
    print(f'  growth with the slow client minus baseline: '
          f'{growth(slow) - growth(base):+.2f} MiB/min; reading rate ratio '
          f'{slow_rate / max(base_rate, 1e-9):.2f}')


if __name__ == '__main__':
    main()
