"""A ``/showTrajectory`` client that sees every feedback of its goal, the last one included.

The server publishes its final feedback (stage ``shown`` with the chosen motions, listing 6.5
has no result fields for them) just before the result. Feedback and result travel on
separate topics, and actionlib's client drops feedback that arrives after the result, so a
plain ``feedback_cb`` loses the selection now and then. This client reads the feedback topic
itself and, after the result, waits briefly for the final stage.
"""
from __future__ import annotations

import json
import threading
from collections.abc import Callable

import actionlib
import rospy

from tams_pour.msg import (
    ShowTrajectoryAction,
    ShowTrajectoryActionFeedback,
    ShowTrajectoryGoal,
    ShowTrajectoryResult,
)

FINAL_STAGES = ('shown', 'error')


def is_final(state: dict) -> bool:
    return str(state.get('stage', '')).startswith(FINAL_STAGES)


class ShowClient:
    """Send ShowTrajectory goals and collect their JSON ``task_state`` feedback."""

    def __init__(self, namespace: str = '/showTrajectory') -> None:
        self.client = actionlib.SimpleActionClient(namespace, ShowTrajectoryAction)
        self._lock = threading.Condition()
        self._states: dict = {}            # goal id of our goals -> decoded task states
        self._listeners: dict = {}         # goal id -> callback
        self._feedback = rospy.Subscriber(namespace + '/feedback', ShowTrajectoryActionFeedback,
                                          self._on_feedback, queue_size=100)

    def wait_for_server(self, timeout: float) -> bool:
        """The action server is up and our own feedback subscription is connected to it."""
        deadline = rospy.Time.now() + rospy.Duration(timeout)
        if not self.client.wait_for_server(rospy.Duration(timeout)):
            return False
        while self._feedback.get_num_connections() == 0:
            if rospy.Time.now() > deadline or rospy.is_shutdown():
                return False
            rospy.sleep(0.02)
        return True

    def _on_feedback(self, message) -> None:
        try:
            state = json.loads(message.feedback.task_state)
        except ValueError:
            rospy.logwarn('show_client: feedback is not JSON: %r', message.feedback.task_state)
            return
        goal_id = message.status.goal_id.id
        with self._lock:
            if goal_id not in self._states:           # another client's goal
                return
            self._states[goal_id].append(state)
            listener = self._listeners.get(goal_id)
            self._lock.notify_all()
        if listener:
            listener(state)

    def show(self, goal: ShowTrajectoryGoal, timeout: float,
             on_state: Callable[[dict], None] | None = None,
             final_wait: float = 3.0) -> tuple[ShowTrajectoryResult | None, list[dict]]:
        """Send ``goal``, wait for its result and its final feedback.

        Returns
        -------
        (result or None on timeout, every feedback state of this goal in order)
        """
        # the goal id is only known once sent: hold feedback delivery until it is registered
        with self._lock:
            self.client.send_goal(goal)
            goal_id = self.client.gh.comm_state_machine.action_goal.goal_id.id
            self._states[goal_id] = []
            if on_state:
                self._listeners[goal_id] = on_state
        if not self.client.wait_for_result(rospy.Duration(timeout)):
            return None, self._pop(goal_id)
        deadline = rospy.Time.now() + rospy.Duration(final_wait)
        with self._lock:
            while not any(is_final(s) for s in self._states[goal_id]) \
                    and rospy.Time.now() < deadline and not rospy.is_shutdown():
                self._lock.wait(0.05)
        return self.client.get_result(), self._pop(goal_id)

    def _pop(self, goal_id: str) -> list[dict]:
        with self._lock:
            self._listeners.pop(goal_id, None)
            return self._states.pop(goal_id, [])

    def status_text(self) -> str:
        return self.client.get_goal_status_text()
