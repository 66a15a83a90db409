"""The rosbridge v2 server with real clients (runs under test/bridge.test).

roslibpy (the Python twin of roslibjs) against the bridge for topics, services, parameters and
the /showTrajectory action of a real trajectory server; bare WebSocket clients for malformed
and hostile input, 100 clients at once, a storm of 200 reconnects and a client that stops
reading a high-rate topic.
"""
import asyncio
import json
import threading
import time

import numpy as np
import pytest
import roslibpy
import rospy
from extracted import extracted_lab, trajectory_server
from geometry_msgs.msg import Pose, PoseStamped
from roslibpy.ros1.actionlib import ActionClient, Goal
from sensor_msgs.msg import JointState
from std_msgs.msg import Int32, String
from std_srvs.srv import SetBool, SetBoolResponse
from tornado.websocket import websocket_connect
from ws_client import Client, alive, bridge_pid, resident_kib, run

from tams_pour.srv import Smooth


@pytest.fixture(scope='module')
def system(tmp_path_factory):
    bag, summary = extracted_lab(tmp_path_factory, 4, 1, '1')
    process = trajectory_server(bag)
    rospy.init_node('test_bridge', anonymous=True, disable_signals=True)
    calls = []

    def echo(request):
        calls.append(request.data)
        return SetBoolResponse(success=request.data, message=f'echo {request.data}')
    rospy.Service('/tams_pour/test/echo', SetBool, echo)
    rospy.wait_for_service('/smooth', 60)
    ros = roslibpy.Ros('127.0.0.1', 9090)
    ros.run(timeout=20)
    yield ros, json.loads(summary.read_text()), calls
    ros.close()
    process.terminate()
    process.wait(10)


def wait_for(predicate, timeout=10.0):
    deadline = time.time() + timeout
    while not predicate():
        assert time.time() < deadline, 'timed out'
        time.sleep(0.02)


def random_poses(n, seed=0):
    rng = np.random.default_rng(seed)
    poses = []
    for x in rng.normal(0, 0.1, (n, 7)):
        p = Pose()
        p.position.x, p.position.y, p.position.z = x[:3]
        q = x[3:] / np.linalg.norm(x[3:])
        p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w = q
        poses.append(p)
    return poses


def pose_json(p):
    return {'position': {'x': p.position.x, 'y': p.position.y, 'z': p.position.z},
            'orientation': {'x': p.orientation.x, 'y': p.orientation.y, 'z': p.orientation.z,
                            'w': p.orientation.w}}


# -- roslibpy: topics, services, parameters, an action ---------------------------------------

def test_a_client_publishes_to_ros_and_ros_publishes_to_the_client(system):
    ros, _, _ = system
    from_client = []
    rospy.Subscriber('/tams_pour/test/in', PoseStamped, from_client.append)
    out = rospy.Publisher('/tams_pour/test/out', JointState, queue_size=10)
    to_client = []
    listener = roslibpy.Topic(ros, '/tams_pour/test/out', 'sensor_msgs/JointState')
    listener.subscribe(to_client.append)
    talker = roslibpy.Topic(ros, '/tams_pour/test/in', 'geometry_msgs/PoseStamped')
    talker.advertise()
    wait_for(lambda: out.get_num_connections() > 0)
    talker.publish(roslibpy.Message({'header': {'frame_id': 'glass', 'stamp': {'secs': 12,
                                                                               'nsecs': 5}},
                                     'pose': {'position': {'x': 0.125, 'z': -0.5}}}))
    out.publish(JointState(name=['a', 'b'], position=[0.5, -1.25], velocity=[float('nan'), 0]))
    wait_for(lambda: from_client and to_client)
    got = from_client[0]
    assert got.header.frame_id == 'glass' and got.header.stamp == rospy.Time(12, 5)
    assert (got.pose.position.x, got.pose.position.y, got.pose.position.z) == (0.125, 0, -0.5)
    assert got.pose.orientation.w == 0.0                  # missing fields keep the default
    assert to_client[0]['name'] == ['a', 'b'] and to_client[0]['position'] == [0.5, -1.25]
    assert to_client[0]['velocity'] == [None, 0.0]        # NaN as null: JSON a browser parses
    listener.unsubscribe()
    talker.unadvertise()


def test_a_topic_a_client_unadvertised_leaves_the_graph_after_the_linger(system):
    """The bridge's publisher outlives its last client by ~linger (5 s), no longer, and
    rosapi stops listing it then: a third-party roslibjs client saw its unadvertised topic
    still listed 15 s later (rosapi listed the master's topic types, which keep every topic
    ever published)."""
    import rosgraph
    ros, _, _ = system
    master = rosgraph.Master('/test_bridge_linger')
    topic = '/tams_pour/test/linger'

    def published():
        return any(name == topic for name, _ in master.getSystemState()[0])
    talker = roslibpy.Topic(ros, topic, 'std_msgs/String')
    talker.advertise()
    wait_for(published)
    talker.publish(roslibpy.Message({'data': 'once'}))
    gone_from = time.time()
    talker.unadvertise()
    wait_for(lambda: not published(), timeout=15.0)
    assert time.time() - gone_from <= 5.0 + 2.0
    listed = ros.get_topics()
    assert topic not in listed, listed
    assert '/showTrajectory/feedback' in listed         # one with a publisher still is


def test_smooth_through_the_bridge_equals_the_direct_call(system):
    ros, _, _ = system
    poses = random_poses(60)
    direct = rospy.ServiceProxy('/smooth', Smooth)(5, poses).outputPoses
    service = roslibpy.Service(ros, '/smooth', 'tams_pour/Smooth')
    bridged = service.call(roslibpy.ServiceRequest(
        {'kernels': 5, 'inputPoses': [pose_json(p) for p in poses]}), timeout=30)
    assert len(bridged['outputPoses']) == len(direct) == 60
    for a, b in zip(bridged['outputPoses'], direct):
        assert a['position']['x'] == pytest.approx(b.position.x, abs=1e-12)
        assert a['orientation']['w'] == pytest.approx(b.orientation.w, abs=1e-12)


def test_a_service_error_reaches_the_caller_with_the_servers_reason(system):
    ros, _, _ = system
    service = roslibpy.Service(ros, '/smooth', 'tams_pour/Smooth')
    with pytest.raises(roslibpy.core.ServiceException, match='~smooth_max_kernels'):
        service.call(roslibpy.ServiceRequest({'kernels': 6000, 'inputPoses': [
            pose_json(p) for p in random_poses(6000)]}), timeout=30)


def test_service_arguments_as_a_list_are_the_request_fields_in_order(system):
    async def check():
        client = await Client.connect()
        answer = await client.call('/tams_pour/test/echo', [True], 'list')
        assert answer['result'] and answer['values'] == {'success': True, 'message': 'echo True'}
        answer = await client.call('/tams_pour/test/echo', [True, 2], 'too many')
        assert not answer['result']
        assert '2 arguments for std_srvs/SetBoolRequest' in answer['values']
        client.close()
    run(check())


# -- services a client serves (advertise_service, service_response, unadvertise_service) -----

def provider_of(service):
    """The node the master names for ``service``, or None."""
    import rosgraph
    found = [nodes for name, nodes in rosgraph.Master('/test_bridge').getSystemState()[2]
             if name == service]
    return found[0][0] if found else None


def test_a_client_serves_a_ros_service_and_a_false_result_fails_the_call(system):
    """roslibpy's Service.advertise: a ROS caller gets the client's answer; the client's
    False fails the call with its values; unadvertised, the service leaves the graph."""
    ros, _, _ = system
    seen = []

    def serve(request, response):
        seen.append(request)
        response['success'] = not request['data']
        response['message'] = f'roslibpy saw {request["data"]}'
        return request['data'] is not None and len(seen) != 2     # the second call fails
    name = '/tams_pour/test/client_served'
    service = roslibpy.Service(ros, name, 'std_srvs/SetBool')
    service.advertise(serve)
    rospy.wait_for_service(name, 10)
    assert provider_of(name) == '/bridge'
    proxy = rospy.ServiceProxy(name, SetBool)
    answer = proxy(True)
    assert (answer.success, answer.message) == (False, 'roslibpy saw True')
    assert seen == [{'data': True}]
    with pytest.raises(rospy.ServiceException, match='failed the call.*roslibpy saw False'):
        proxy(False)
    assert proxy(False).message == 'roslibpy saw False'
    service.unadvertise()
    wait_for(lambda: provider_of(name) is None)
    with pytest.raises(rospy.ServiceException):
        rospy.ServiceProxy(name, SetBool)(True)


def test_a_served_call_fails_when_its_client_leaves_or_never_answers(system):
    """A ROS caller is never left waiting: the client closing fails its call at once, a
    client that does not answer fails it after ~client_call_timeout (3 s in bridge.test)."""
    name = '/tams_pour/test/client_silent'

    async def check():
        for ending in ('leaves', 'silent'):
            client = await Client.connect()
            client.send({'op': 'advertise_service', 'service': name, 'type': 'std_srvs/SetBool',
                         'id': 'a1'})
            await asyncio.to_thread(rospy.wait_for_service, name, 10)
            call = asyncio.ensure_future(asyncio.to_thread(
                rospy.ServiceProxy(name, SetBool), True))
            request = await client.until(lambda f: f['op'] == 'call_service')
            assert request['service'] == name and request['args'] == {'data': True}
            assert request['id'].startswith(f'service_request:{name}:')
            if ending == 'leaves':
                client.close()
                with pytest.raises(rospy.ServiceException, match='went away'):
                    await call
            else:
                with pytest.raises(rospy.ServiceException, match='did not answer .* within 3 s'):
                    await call
                late = {'op': 'service_response', 'service': name, 'id': request['id'],
                        'values': {'success': True, 'message': ''}, 'result': True}
                client.send(late)
                status = await client.until(lambda f: f['op'] == 'status')
                assert 'is waiting for an answer' in status['msg'], status
                client.close()
            await asyncio.to_thread(wait_for, lambda: provider_of(name) is None)
    run(check())


def test_a_client_cannot_take_over_a_service_another_serves(system):
    """A name a ROS node serves, or another client serves, is refused naming who serves it
    (rosbridge_suite advertises over it)."""
    mine = rospy.get_name()
    name = '/tams_pour/test/client_owned'

    async def check():
        first, second = await Client.connect(), await Client.connect()
        second.send({'op': 'advertise_service', 'service': '/tams_pour/test/echo',
                     'type': 'std_srvs/SetBool', 'id': 'x1'})
        status = await second.until(lambda f: f['op'] == 'status' and f.get('id') == 'x1')
        assert f'/tams_pour/test/echo is already served by {mine}' in status['msg'], status
        first.send({'op': 'advertise_service', 'service': name, 'type': 'std_srvs/SetBool'})
        await asyncio.to_thread(rospy.wait_for_service, name, 10)
        second.send({'op': 'advertise_service', 'service': name, 'type': 'std_srvs/SetBool',
                     'id': 'x2'})
        status = await second.until(lambda f: f['op'] == 'status' and f.get('id') == 'x2')
        assert 'already served by another client of this bridge' in status['msg'], status
        second.send({'op': 'unadvertise_service', 'service': name, 'id': 'x3'})
        status = await second.until(lambda f: f['op'] == 'status' and f.get('id') == 'x3')
        assert 'is not advertised by this client' in status['msg'], status
        for bad, reason in (({'type': 'no_pkg/Nothing'}, "unknown service type 'no_pkg/Nothing'"),
                            ({'service': '/gripperControl/force_open'}, 'services_glob')):
            request = {'op': 'advertise_service', 'service': '/tams_pour/test/other',
                       'type': 'std_srvs/SetBool', 'id': 'x4', **bad}
            second.send(request)
            status = await second.until(lambda f: f['op'] == 'status' and f.get('id') == 'x4')
            assert reason in status['msg'], status
        assert provider_of(name) == '/bridge'             # still the first client's
        first.close()
        second.close()
        await asyncio.to_thread(wait_for, lambda: provider_of(name) is None)
    run(check())


def test_parameters_through_rosapi(system):
    ros, _, _ = system
    ros.set_param('/tams_pour/test/limits', {'velocity': [1.5, 3.0], 'name': 'ur5'})
    assert rospy.get_param('/tams_pour/test/limits') == {'velocity': [1.5, 3.0], 'name': 'ur5'}
    assert ros.get_param('/tams_pour/test/limits')['velocity'] == [1.5, 3.0]
    assert ros.get_param('/trajectory_server/trajectories').endswith('trajectories.bag')
    names = ros.get_params()
    assert '/tams_pour/test/limits/name' in names and '/run_id' not in names
    with pytest.raises(Exception, match="parameter /run_id is not in the bridge's params_glob"):
        ros.get_param('/run_id')
    topics = ros.get_topics()
    assert '/client_count' in topics and '/rosout' not in topics     # outside topics_glob
    assert '/smooth' in ros.get_services() and '/rosout/get_loggers' not in ros.get_services()
    assert ros.get_topic_type('/client_count') == 'std_msgs/Int32'
    servers = []
    ros.get_action_servers(servers.append)
    wait_for(lambda: servers)
    assert '/showTrajectory' in servers[0]['action_servers']


def test_show_trajectory_action_through_its_topics(system):
    ros, summary, _ = system
    client = ActionClient(ros, '/showTrajectory', 'tams_pour/ShowTrajectoryAction')
    feedback = []
    goal = Goal(client, roslibpy.Message({'trajectory_ids': [2, 0], 'max_distance': 0.5}))
    goal.on('feedback', lambda f: feedback.append(json.loads(f['task_state'])))
    goal.send()
    result = goal.wait(60)
    assert result == {'success': True}
    assert goal.status['status'] == 3                      # SUCCEEDED
    wait_for(lambda: feedback and feedback[-1]['stage'] == 'shown', 5)
    assert [m['id'] for m in feedback[-1]['motions']] == [2, 0]
    assert feedback[-1]['motions'][0]['configuration'] == summary[2]['configuration']
    client.dispose()


def test_throttle_rate_sends_at_most_one_message_per_period_and_the_newest(system):
    out = rospy.Publisher('/tams_pour/test/counter', Int32, queue_size=100)
    stop = threading.Event()
    sent = []

    def publish():
        i = 0
        while not stop.is_set():
            out.publish(Int32(i))
            sent.append((time.monotonic(), i))
            i += 1
            time.sleep(0.01)                                  # 100 Hz

    async def check():
        client = await Client.connect()
        client.send({'op': 'subscribe', 'topic': '/tams_pour/test/counter',
                     'type': 'std_msgs/Int32', 'throttle_rate': 250, 'id': 'slow'})
        await asyncio.sleep(0.5)
        threading.Thread(target=publish, daemon=True).start()
        await client.until(lambda f: f['op'] == 'publish')
        loop = asyncio.get_running_loop()
        arrivals = []
        end = loop.time() + 3.0
        while loop.time() < end:
            frame = await client.until(lambda f: f['op'] == 'publish', 2)
            arrivals.append((loop.time(), frame['msg']['data']))
        stop.set()
        client.close()
        return arrivals
    arrivals = run(check())
    times = np.array([t for t, _ in arrivals])
    assert len(arrivals) >= 10                                # 3 s at one per 250 ms
    assert np.all(np.diff(times) > 0.2) and 0.24 < np.median(np.diff(times)) < 0.27
    values = [v for _, v in arrivals]
    assert values == sorted(values) and np.all(np.diff(values) >= 15)   # the newest, not the next


# -- refusals and bad input ------------------------------------------------------------------

def test_names_outside_the_whitelists_are_refused_with_the_reason(system):
    async def check():
        client = await Client.connect()
        client.send({'op': 'subscribe', 'topic': '/rosout', 'type': 'rosgraph_msgs/Log',
                     'id': 's1'})
        status = await client.until(lambda f: f['op'] == 'status')
        assert status['id'] == 's1'
        assert "/rosout is not in the bridge's topics_glob" in status['msg']
        answer = await client.call('/gripperControl/force_open', {}, 'c1')
        assert answer['result'] is False and 'services_glob' in answer['values']
        client.send({'op': 'publish', 'topic': '/scaled_pos_joint_traj_controller/'
                     'follow_joint_trajectory/cancel', 'msg': {}, 'id': 'p1'})
        status = await client.until(lambda f: f['op'] == 'status' and f.get('id') == 'p1')
        assert status['id'] == 'p1' and 'topics_glob' in status['msg']
        client.close()
    run(check())


def test_malformed_and_wrong_messages_get_a_status_and_the_connection_survives(system):
    async def check():
        client = await Client.connect()
        cases = [('not json at all', 'malformed JSON'),
                 ('{"op": "publish", ', 'malformed JSON'),
                 ('[1, 2, 3]', 'expected a JSON object with "op"'),
                 ('[' * 100000 + ']' * 100000, 'malformed JSON'),
                 (json.dumps({'op': 'explode', 'id': 'x'}), "unknown or unsupported op 'explode'"),
                 (json.dumps({'op': 'subscribe', 'topic': 'relative', 'id': 'x'}),
                  'absolute name'),
                 (json.dumps({'op': 'subscribe', 'topic': '/tams_pour/x', 'type': 'no/Type',
                              'id': 'x'}), "unknown message type 'no/Type'"),
                 (json.dumps({'op': 'subscribe', 'topic': '/tams_pour/x', 'type': 'std_msgs/Int32',
                              'queue_length': 'many', 'id': 'x'}), '"queue_length" as an integer'),
                 (json.dumps({'op': 'publish', 'topic': '/tams_pour/test/in', 'id': 'x',
                              'type': 'geometry_msgs/PoseStamped',
                              'msg': {'pose': {'position': {'x': 'left'}}}}),
                  'pose.position.x: expected a number (float64), got "left"'),
                 (json.dumps({'op': 'call_service', 'service': '/tams_pour/test/echo', 'id': 'x',
                              'args': {'data': 'yes'}}), 'data: expected true or false')]
        for text, reason in cases:
            client.send(text)
            status = await client.until(lambda f: f['op'] == 'status')
            assert reason in status['msg'], (text[:40], status)
        answer = await client.call('/tams_pour/test/echo', {'data': True}, 'after')
        assert answer['result'] and answer['values']['success'] is True
        client.close()
    run(check())


def test_one_clients_bad_requests_do_not_disturb_another(system):
    """rosbridge_suite #249: a bad request of one client broke the others."""
    ros, _, _ = system
    out = rospy.Publisher('/tams_pour/test/steady', Int32, queue_size=100)

    async def check():
        good, bad = await Client.connect(), await Client.connect()
        good.send({'op': 'subscribe', 'topic': '/tams_pour/test/steady', 'type': 'std_msgs/Int32'})
        await asyncio.sleep(0.5)
        stop = threading.Event()

        def publish():
            i = 0
            while not stop.is_set():
                out.publish(Int32(i))
                i += 1
                time.sleep(0.01)
        threading.Thread(target=publish, daemon=True).start()
        for _ in range(50):
            bad.send('{"op": "call_service", "service": 7}')
            for op in ('subscribe', 'advertise'):
                bad.send({'op': op, 'topic': '/tams_pour/test/steady', 'type': 'std_msgs/String'})
        seen = [f for f in [await good.until(lambda f: f['op'] == 'publish') for _ in range(50)]]
        answer = await good.call('/tams_pour/test/echo', {'data': True}, 'good')
        statuses = [await bad.until(lambda f: f['op'] == 'status') for _ in range(3)]
        stop.set()
        values = [f['msg']['data'] for f in seen]
        assert values == sorted(values) and len(set(values)) == 50
        assert answer['result']
        assert any('subscribed as std_msgs/Int32' in s['msg'] for s in statuses), statuses
        good.close()
        bad.close()
    run(check())


def test_a_frame_larger_than_the_limit_closes_only_that_connection(system):
    pid = bridge_pid()

    async def check():
        other = await Client.connect()
        huge = await Client.connect()
        huge.send(json.dumps({'op': 'publish', 'topic': '/tams_pour/test/in',
                              'msg': {'header': {'frame_id': 'x' * (17 * 2 ** 20)}}}))
        assert await huge.receive(30) is None               # closed by the bridge (1009)
        answer = await other.call('/tams_pour/test/echo', {'data': False}, 'still')
        assert answer['result'] and answer['values']['success'] is False
        other.close()
    run(check())
    assert alive(pid)


def test_a_flood_of_operations_is_rate_limited_and_answered(system):
    async def check():
        client = await Client.connect()
        for i in range(1200):
            client.send({'op': 'call_service', 'service': '/tams_pour/test/nothing', 'id': i})
        answers = [await client.until(lambda f: f['op'] == 'service_response', 60)
                   for _ in range(1200)]
        assert sorted(a['id'] for a in answers) == list(range(1200))   # every call answered
        reasons = [a['values'] for a in answers]
        assert any('too fast' in r for r in reasons)
        assert any('unanswered' in r or 'not available' in r for r in reasons)
        client.close()
    run(check())


# -- many clients, reconnect storms, slow clients -------------------------------------------

def client_count():
    return rospy.wait_for_message('/client_count', Int32, 5).data


def test_100_clients_at_once_each_subscribe_and_call_without_a_lost_reply(system):
    """rosbridge_suite #403, #425: hangs under many concurrent clients."""
    _, _, calls = system
    out = rospy.Publisher('/tams_pour/test/broadcast', String, queue_size=10, latch=True)
    out.publish(String('hello'))
    calls.clear()

    async def one(i):
        client = await Client.connect()
        client.send({'op': 'subscribe', 'topic': '/tams_pour/test/broadcast',
                     'type': 'std_msgs/String', 'id': f'sub{i}'})
        answer = await client.call('/tams_pour/test/echo', {'data': i % 2 == 0}, f'call{i}', 60)
        message = await client.until(lambda f: f['op'] == 'publish', 30)
        return client, answer, message

    async def check():
        results = await asyncio.wait_for(asyncio.gather(*(one(i) for i in range(100))), 90)
        assert client_count() >= 100
        for i, (client, answer, message) in enumerate(results):
            assert answer['result'] and answer['values']['success'] is (i % 2 == 0)
            assert message['msg'] == {'data': 'hello'}        # the latched message, to each
            client.close()
    run(check())
    assert len(calls) == 100
    wait_for(lambda: client_count() <= 1, 10)                # roslibpy's own connection stays


def test_200_connect_disconnect_cycles_in_20_seconds(system):
    """rosbridge_suite #783: a storm of page refreshes crashed it."""
    pid = bridge_pid()

    async def refresh(i):
        client = await Client.connect()
        client.send({'op': 'subscribe', 'topic': '/showTrajectory/status',
                     'type': 'actionlib_msgs/GoalStatusArray'})
        client.send({'op': 'advertise', 'topic': '/showTrajectory/goal',
                     'type': 'tams_pour/ShowTrajectoryActionGoal'})
        client.send({'op': 'call_service', 'service': '/rosapi/get_param', 'id': i,
                     'args': {'name': '/trajectory_server/trajectories'}})
        if i % 2:                                   # half wait for the answer, half leave early
            await client.until(lambda f: f['op'] == 'service_response')
        client.close()

    async def check():
        started = time.monotonic()
        for first in range(0, 200, 10):
            await asyncio.gather(*(refresh(i) for i in range(first, first + 10)))
        return time.monotonic() - started
    elapsed = run(check())
    assert elapsed < 20, f'200 cycles took {elapsed:.1f} s'
    assert alive(pid)
    wait_for(lambda: client_count() <= 1, 10)

    async def after():
        client = await Client.connect()
        answer = await client.call('/rosapi/get_param', {'name': '/trajectory_server/trajectories'},
                                   'after')
        assert answer['result'] and answer['values']['value'].endswith('trajectories.bag"')
        client.close()
    run(after())


def test_a_client_that_stops_reading_a_fast_topic_costs_bounded_memory(system):
    """rosbridge_suite #192: memory grew without bound behind a slow client (short version;
    bench/bridge_soak.py runs it for 60 s)."""
    pid = bridge_pid()
    out = rospy.Publisher('/tams_pour/test/fast', JointState, queue_size=1000)
    names = [f'joint_{i}' for i in range(100)]
    stop = threading.Event()

    def publish():
        message = JointState(name=names, position=list(np.linspace(0, 1, 100)))
        while not stop.is_set():
            out.publish(message)                               # about 1 kHz, 4 kB each in JSON
            time.sleep(0.001)

    async def check():
        slow, fast = await Client.connect(), await Client.connect()
        for client in (slow, fast):
            client.send({'op': 'subscribe', 'topic': '/tams_pour/test/fast',
                         'type': 'sensor_msgs/JointState', 'queue_length': 10})
        threading.Thread(target=publish, daemon=True).start()
        await slow.until(lambda f: f['op'] == 'publish')       # then never reads again
        samples, received = [], 0
        loop = asyncio.get_running_loop()
        end = loop.time() + 14
        next_sample = loop.time() + 4                          # after the kernel buffers fill
        while loop.time() < end:
            frame = await fast.receive(5)
            received += frame is not None and frame['op'] == 'publish'
            if loop.time() >= next_sample:
                samples.append(resident_kib(pid))
                next_sample += 1
        stop.set()
        slow.close()
        fast.close()
        return samples, received
    samples, received = run(check())
    growth = max(samples) - samples[0]
    print(f'bridge RSS {samples[0] / 1024:.1f} .. {max(samples) / 1024:.1f} MiB over '
          f'{len(samples)} s, the reading client got {received} messages')
    assert received > 3000                                    # the other client keeps up
    assert growth < 8 * 1024, samples                         # flat: bounded queues


def test_a_page_of_another_site_is_refused_with_the_reason(system):
    """Cross-site WebSocket hijacking: a page of any site open in the robot PC's browser
    reaches the loopback bridge; its browser sends that site's Origin, which is refused."""
    from tornado.httpclient import HTTPRequest

    async def opened(origin):
        headers = {'Origin': origin} if origin else {}
        connection = await asyncio.wait_for(websocket_connect(HTTPRequest(
            'ws://127.0.0.1:9090/', headers=headers)), 10)
        return Client(connection)

    async def check():
        forged = await opened('http://evil.example.com')
        assert await forged.receive() is None                  # closed at once
        assert forged.connection.close_code == 1008
        assert 'origin http://evil.example.com is not allowed' in forged.connection.close_reason
        for origin in ('http://127.0.0.1:8000', 'http://localhost:8000', None):
            client = await opened(origin)                       # the page's own, or no browser
            answer = await client.call('/rosapi/get_param',
                                       {'name': '/trajectory_server/trajectories'}, origin)
            assert answer['result'], (origin, answer)
            client.close()
    run(check())


def test_the_arms_limits_and_safety_settings_are_read_only_through_the_bridge(system):
    ros, _, _ = system
    assert ros.get_param('/trajectory_server/trajectories').endswith('trajectories.bag')
    before = rospy.get_param('/trajectory_server')
    for name in ('/trajectory_server/driver_timeout', '/trajectory_server/planner/max_velocity'):
        with pytest.raises(Exception, match='read-only through the bridge'):
            ros.set_param(name, 99.0)
    for name in ('/trajectory_server', '/'):           # outside params_glob: refused first
        with pytest.raises(Exception, match='read-only|params_glob'):
            ros.set_param(name, 99.0)
    with pytest.raises(Exception, match='read-only through the bridge'):
        ros.delete_param('/trajectory_server/trajectories')
    assert rospy.get_param('/trajectory_server') == before

    async def reload():
        client = await Client.connect()
        answer = await client.call('/trajectory_server/reload', {}, 'reload')
        assert not answer['result'] and 'services_glob' in str(answer['values'])
        client.close()
    run(reload())
