"""/serve on the simulated cell with the rack (runs under test/serve.test): orders refused
before anything moves; from the page (headless Chromium through the bridge) a three-order
serve from two bottles, poured and the bottles back in their slots, a refused serve showing
its reason, and the page's Stop during a pour."""
import json
import threading

import actionlib
import numpy as np
import pytest
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalStatus
from cell_moves import wait_until
from extracted import extracted_lab, trajectory_server
from page_driver import fill, open_page, page_errors, press, text_of, wait_text
from recorder import Messages
from selenium.webdriver.support.ui import Select
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from tams_pour.cell.config import load_cell
from tams_pour.cell.rack import load_rack
from tams_pour.msg import (
    LiquidState,
    ServeAction,
    ServeActionFeedback,
    ServeGoal,
    ServeOrder,
)
from tams_pour.ros.conversions import transform_from_transform_msg


@pytest.fixture(scope='module')
def world(tmp_path_factory):
    bag, _ = extracted_lab(tmp_path_factory, 6, 2, '2,8')
    # The browser, the bridge and the cell share the two cores here, and the inputs come
    # late at times: with the watchdogs' defaults 3 of 13 pours of these trials were ended by
    # a fault of lateness (joint states 0.27 s apart; the scale 7 g behind the wrist at
    # 70 g/s, its readings stamped on arrival), with the browser in the idle class.
    # Python-driven serves on the same cell (no browser, no bridge) had none in 19 pours.
    # This suite tests the serve and the page; test/fail_safe.test tests the watchdogs at
    # their defaults (docs/results.md, 2026-12-24 seventh).
    process = trajectory_server(bag, params=(
        '_serve:=true', '_fail_safe/watch/joints_floor:=0.5', '_fail_safe/watch/wrist_floor:=0.5',
        '_fail_safe/accept_slack:=0.4', '_fail_safe/watch/disagreement:=0.012',
        '_fail_safe/watch/low_share:=0.5'))
    rospy.init_node('test_serve', anonymous=True, disable_signals=True)
    cell = load_cell()
    client = actionlib.SimpleActionClient('/serve', ServeAction)
    assert client.wait_for_server(rospy.Duration(90))
    buffer = tf2_ros.Buffer()
    tf2_ros.TransformListener(buffer)
    out = dict(cell=cell, rack=load_rack(cell), client=client, buffer=buffer,
               liquid=Messages('/sim_cell/liquid', LiquidState, 100),
               held=Messages('/sim_cell/held_bottle', String, 10),
               results=Messages('/tams_pour/pour_result', String, 100))
    assert out['liquid'].wait(lambda m: True, 30), 'no /sim_cell/liquid'
    assert out['held'].wait(lambda m: m.data == '', 30), 'the hand is not empty at the start'
    # the page's browser at idle priority: on a real cell it runs on another machine, and
    # here its renderer took the cores from the pour's leases (sent too late: a pour ended
    # short or by a fault)
    out['page'] = open_page(idle=True)
    yield out
    errors = page_errors(out['page'])
    out['page'].quit()
    process.terminate()
    process.wait(10)
    assert not errors, errors                        # no script errors on the page


def serve(world, orders, cancel=None, timeout=600.0):
    """Send a serve of ``orders`` ((bottle, liquid, g, type)); cancel at the first feedback
    matching ``cancel`` ((order, phase, pour phase)). Returns (state, result, feedback keys)."""
    client, seen = world['client'], []
    sent = threading.Event()

    def feedback(f):
        key = (f.order, f.phase, f.pour_phase)
        if not seen or seen[-1] != key:
            seen.append(key)
        if cancel is not None and key == cancel and not sent.is_set():
            sent.set()
            client.cancel_goal()
    goal = ServeGoal(orders=[ServeOrder(glass_frame='', bottle=b, liquid=liquid, amount=g,
                                        type=kind) for b, liquid, g, kind in orders])
    client.send_goal(goal, feedback_cb=feedback)
    assert client.wait_for_result(rospy.Duration(timeout)), 'no serve result'
    return client.get_state(), client.get_result(), seen


def bottle_offsets(world):
    """Each rack bottle's (mm off its slot's centre, deg off upright, mm of its bottom above
    the table), from tf."""
    out = {}
    for slot in world['rack'].slots:
        msg = world['buffer'].lookup_transform(slot.frame, slot.bottle_frame, rospy.Time(0),
                                               rospy.Duration(3))
        slot2mouth = transform_from_transform_msg(msg.transform)
        out[slot.name] = (float(np.hypot(*slot2mouth[:2, 3])) * 1e3,
                          float(np.degrees(np.arccos(np.clip(slot2mouth[2, 2], -1, 1)))),
                          (slot2mouth[2, 3] - slot.bottle.height) * 1e3)
    return out


def arm_state(names):
    """The arm's joint positions now (a fresh /joint_states message: no recorder at 125 Hz
    takes a core's share from the cell while it pours)."""
    while True:
        msg = rospy.wait_for_message('/joint_states', JointState, 10)
        if list(msg.name[:6]) == list(names):
            return np.array(msg.position[:6])


def test_a_bad_order_refuses_the_serve_before_anything_moves(world):
    before = arm_state(world['cell'].joint_names)
    state, result, seen = serve(world, [('front', '', 50.0, 'normal'),
                                        ('middle', '', 30.0, 'normal')])
    assert state == GoalStatus.ABORTED
    assert "order 1: no slot 'middle' in the rack (slots: front, back)" in result.reason
    assert [r.status for r in result.rows] == ['refused', 'refused']
    assert all('no slot' in r.reason for r in result.rows)
    assert seen == []
    # a type no recorded motion of this lab pours (configurations 2 and 8)
    state, result, seen = serve(world, [('front', '', 50.0, 'slow')])
    assert state == GoalStatus.ABORTED and seen == []
    assert "order 0: there is no valid motion of type 'slow' (recorded: normal, spout)" \
        in result.reason
    after = arm_state(world['cell'].joint_names)
    assert np.abs(after - before).max() < 1e-6, 'the arm moved for a refused serve'


def queue(page, orders):
    """Fill the page's serve queue with ``orders`` ((slot, g, type)) from a cleared one."""
    wait_text(page, 'connection', '^connected$')
    press(page, 'serve-clear')
    for slot, grams, kind in orders:
        Select(page.find_element('id', 'serve-bottle')).select_by_value(slot)
        fill(page, 'serve-grams', grams)
        Select(page.find_element('id', 'serve-type')).select_by_visible_text(kind)
        press(page, 'serve-add')


def watch_phases(page):
    """From now on the page records every phase its serve rows show (read by
    :func:`phases_seen`): the test does not poll the browser while the cell pours, since on
    two cores the browser's work delayed the pour's leases."""
    page.execute_script("""
        window.servePhases = [];
        const last = {};
        new MutationObserver(() => {
          document.querySelectorAll('[id^=serve-phase-]').forEach((cell) => {
            if (last[cell.id] === cell.textContent) return;
            last[cell.id] = cell.textContent;
            window.servePhases.push(`${cell.id}=${cell.textContent}`);
          });
        }).observe(document.getElementById('serve-queue'),
                   {subtree: true, childList: true, characterData: true});""")


def phases_seen(page, k):
    return [p.split('=', 1)[1] for p in page.execute_script('return window.servePhases')
            if p.startswith(f'serve-phase-{k}=')]


def serve_result(world, since, timeout=30):
    """The serve's result on /tams_pour/pour_result (JSON) after ``since``."""
    found = world['results'].wait(lambda m: '"/serve"' in m.data, timeout, since)
    assert found, 'no /serve result on /tams_pour/pour_result'
    return json.loads(found[-1].data)


def test_a_three_order_serve_from_the_page_pours_and_puts_the_bottles_back(world):
    page = world['page']
    # the rack's bottles are offered, with their liquids
    wait_text(page, 'serve-bottle', 'front: water')
    assert 'back: simple_syrup' in text_of(page, 'serve-bottle')
    queue(page, [('front', 40, 'normal'), ('back', 30, 'normal'), ('front', 20, 'normal')])
    spilled_before = world['liquid'].last().spilled
    watch_phases(page)
    sent = rospy.get_time()
    press(page, 'serve-btn')
    rows = serve_result(world, sent, 600)['rows']
    line = wait_text(page, 'serve-result', r'^(served|not served)', 30)
    summary = [(r['slot'], r['status'], r['poured_g'], r['error_g'], r['reason']) for r in rows]
    assert [r['slot'] for r in rows] == ['front', 'back', 'front'], summary
    # the scale glass's orders within 5 g each (issue 30), weighed by the scale
    assert all(r['status'] in ('served', 'missed') and abs(r['error_g']) <= 5.0
               and r['poured_by'] == 'scale' for r in rows), summary
    # the page shows each row's status, its poured grams and its last phase
    for k, r in enumerate(rows):
        assert text_of(page, f'serve-status-{k}') == r['status']
        assert text_of(page, f'serve-poured-{k}') == f"{r['poured_g']:.1f}"
        assert text_of(page, f'serve-phase-{k}') == 'place'
        # live, each row went pick -> the pour's phases -> place
        seen = phases_seen(page, k)
        assert seen[0] == '-' and seen[1] == 'pick' and seen[-1] == 'place', seen
        assert 'pour: pour' in seen, seen
    assert line.startswith('served' if all(r['status'] == 'served' for r in rows)
                           else 'not served')
    # nothing spilled (the simulated liquid's ground truth); the wrist weighed the bottles
    # as the simulated liquid filled them (450 g, the front one less its first order)
    assert world['liquid'].last().spilled - spilled_before < 0.05
    assert abs(rows[0]['fill_g'] - 450.0) < 10.0 and abs(rows[1]['fill_g'] - 450.0) < 10.0
    assert abs(rows[2]['fill_g'] - (450.0 - rows[0]['poured_g'])) < 10.0, summary
    # every bottle back in its slot within 5 mm, upright within 0.5 deg, on the table
    wait_until(lambda: world['held'].last().data == '', 10, 'the hand empty')
    for name, (off, tilt, height) in bottle_offsets(world).items():
        assert off < 5.0 and tilt < 0.5 and abs(height) < 0.5, (name, off, tilt, height)


def test_the_page_shows_why_a_serve_is_refused(world):
    page = world['page']
    queue(page, [('back', 40, 'normal'), ('front', 900, 'normal')])
    press(page, 'serve-btn')
    line = wait_text(page, 'serve-result', r'^not served', 30)
    assert 'order 1: 900 g is more than a full water_075 bottle holds' in line
    assert text_of(page, 'serve-status-0') == text_of(page, 'serve-status-1') == 'refused'


def test_the_pages_stop_in_a_pour_brings_the_bottle_upright_and_back_to_its_slot(world):
    page = world['page']
    queue(page, [('front', 80, 'normal'), ('back', 30, 'normal')])
    sent = rospy.get_time()
    press(page, 'serve-btn')
    # Stop once the pour tilts (its feedback, read on ROS: the browser is not polled)
    feedback = Messages('/serve/feedback', ServeActionFeedback, 200)
    assert feedback.wait(lambda m: m.feedback.pour_phase == 'pour', 120, sent), 'no pour'
    press(page, 'stop-btn')
    rows = serve_result(world, sent, 120)['rows']
    wait_text(page, 'serve-result', r'^not served', 30)
    assert rows[0]['status'] == 'canceled', rows[0]['reason']
    assert rows[1]['status'] == 'not reached'
    assert text_of(page, 'serve-status-0') == 'canceled'
    wait_until(lambda: world['held'].last().data == '', 10, 'the hand empty')
    for name, (off, tilt, height) in bottle_offsets(world).items():
        assert off < 5.0 and tilt < 0.5 and abs(height) < 0.5, (name, off, tilt, height)
