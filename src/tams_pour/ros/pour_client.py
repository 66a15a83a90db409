"""Call ``/pour`` and get the pour's report from ``/tams_pour/pour_result`` (JSON).

The service answers success or not (listing 6.3); the trajectory server publishes every outcome
on the result topic: what the pour did (grams, fidelity, executed limits) once the arm is back,
or why it was refused (``reason``).
"""
from __future__ import annotations

import json
import threading
from collections.abc import Sequence

import rospy
from std_msgs.msg import String

from tams_pour.srv import Pour


class PourClient:
    def __init__(self, wait: float = 60.0) -> None:
        self._reports: list = []
        self._arrived = threading.Condition()
        rospy.Subscriber('/tams_pour/pour_result', String, self._on_result, queue_size=10)
        rospy.wait_for_service('/pour', wait)
        self._pour = rospy.ServiceProxy('/pour', Pour)
        rospy.sleep(0.5)                      # the result subscription connects

    def _on_result(self, message) -> None:
        with self._arrived:
            self._reports.append(json.loads(message.data))
            self._arrived.notify_all()

    def pour(self, motion: int, parameters: Sequence[float] = (),
             timeout: float = 10.0) -> tuple[bool, dict | None]:
        """Pour motion ``motion``; (service success, its report or refusal with the reason,
        None if none came)."""
        with self._arrived:
            seen = len(self._reports)
        ok = self._pour(motion, list(parameters)).success

        def mine() -> list:
            return [r for r in self._reports[seen:] if r.get('service') == '/pour'
                    and r.get('motion') == motion]
        with self._arrived:
            self._arrived.wait_for(lambda: bool(mine()), timeout)
            reports = mine()
        return ok, (reports[-1] if reports else None)
