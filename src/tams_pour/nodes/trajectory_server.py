"""The trajectory server (thesis 6.8): the extracted motions behind services and an action.

Loads a bag of ``tams_pour/Trajectory`` (``~trajectories``) once and serves, in one node:

- ``/smooth`` (``tams_pour/Smooth``): kernel smoothing of a pose list (thesis 6.6);
- ``/showTrajectory`` (``tams_pour/ShowTrajectory`` action): the analyzer (6.2) selects
  motions by id or by properties, feedback ``task_state`` is JSON with the progress and the
  selectable list of matching motions, and the visualizer (6.3) shows them as markers.

- ``/pour`` (``tams_pour/Pour``), ``/pourHumanly`` (``tams_pour/PourHumanly``) and
  ``/gripperControl`` (``tams_pour/GripperControl``): the pourer (6.4, 6.7), see
  :mod:`tams_pour.ros.pour_service`.

Parameters (private): trajectories (bag path), marker_topic (``/tams_pour/markers``),
color_map (time|tilt|direction|initial|poured; read again for every goal), view (line|arrows),
arrow_every (3), lab_config (scene markers of the recordings' lab); action_ns (the arm's
FollowJointTrajectory), gripper_service (``/gripper/control``), glass_pose_frame (frame of
PourHumanly's glassPose, ``table_top``), planner/<name> (PourParameters: kernels, angle_step,
max_distance, min_tilt, min_plan_completion, point_skip, eef_step ...), cell_config,
bottles_config.

Safety (private, read once; :class:`tams_pour.core.safety.SafetyConfig`): max_glass_tilt (deg, 5),
allow_invalid_motions (false), min_acceleration (rad/s^2, 0.1), min_velocity (rad/s, 0.05),
release_height (m, 0.01), release_tilt (deg, 10), smooth_max_poses (20000),
smooth_max_kernels (200), check_bottle_held (true), driver_timeout (s, 1.5).
"""
from __future__ import annotations

import math
import threading

import actionlib
import rospy
from visualization_msgs.msg import MarkerArray

from tams_pour.msg import (ShowTrajectoryAction, ShowTrajectoryFeedback, ShowTrajectoryResult)
from tams_pour.srv import Smooth, SmoothResponse

from ..core import analysis
from ..core.lab import load_lab
from ..core.smoothing import smooth
from ..ros.bag_io import BagError
from ..ros.markers import arrow_markers, motion_markers, scene_markers
from ..ros.motion_msgs import load_motions, motion_from_poses, poses_from_motion
from ..core.planning import PourParameters
from ..core.safety import SafetyConfig, check_smooth_request
from ..ros.params import load_cell_from_params, param
from ..ros.pour_service import PourService


class TrajectoryServer:
    def __init__(self) -> None:
        path = param('trajectories', '')
        if not path:
            raise ValueError('~trajectories: the bag of extracted motions is not set')
        self.motions = load_motions(path, rospy.logwarn)
        self.lock = threading.Lock()
        self.marker_pub = rospy.Publisher(param('marker_topic', '/tams_pour/markers'),
                                          MarkerArray, queue_size=2, latch=True)
        lab = load_lab(param('lab_config', '') or None)
        glass = lab.cell.raw['glass']
        self.scene = scene_markers(
            'glass', float(glass['outer_radius']), float(glass['height']),
            float(glass['bottom_thickness']), table_z=-float(lab.raw['table_to_glass']['xyz'][2]),
            scale_xyz=lab.raw['scale_in_glass'])
        self.smooth_service = rospy.Service('/smooth', Smooth, self.on_smooth)
        self.show = actionlib.SimpleActionServer('/showTrajectory', ShowTrajectoryAction,
                                                 self.on_show, auto_start=False)
        self.show.start()
        from dataclasses import fields
        planner = {f.name: rospy.get_param('~planner/' + f.name) for f in fields(PourParameters)
                   if rospy.has_param('~planner/' + f.name)}
        PourParameters(**planner)                      # refuses unknown or bad values early
        self.safety = safety_config()
        self.pour = PourService(load_cell_from_params(), self.motions, {
            'action_ns': param('action_ns',
                               '/scaled_pos_joint_traj_controller/follow_joint_trajectory'),
            'gripper_service': param('gripper_service', '/gripper/control'),
            'glass_pose_frame': param('glass_pose_frame', 'table_top'),
            'planner': planner}, self.safety)
        rospy.loginfo('trajectory_server: %d motions from %s (%d valid)', len(self.motions),
                      path, sum(m.meta.valid for m in self.motions))

    # -- /smooth ---------------------------------------------------------------------------------

    def on_smooth(self, request) -> SmoothResponse:
        try:
            check_smooth_request(len(request.inputPoses), int(request.kernels), self.safety)
            motion = motion_from_poses(request.inputPoses)
            result = smooth(motion, int(request.kernels))
        except ValueError as err:
            rospy.logwarn('trajectory_server: /smooth refused: %s', err)
            raise rospy.ServiceException(f'/smooth: {err}') from err
        return SmoothResponse(outputPoses=poses_from_motion(result.motion))

    # -- /showTrajectory ---------------------------------------------------------------------------

    def on_show(self, goal) -> None:
        feedback = ShowTrajectoryFeedback()
        try:
            selection = analysis.Selection(
                tuple(goal.trajectory_ids), tuple(goal.configurationFilters), goal.filter,
                goal.pour_amount_max, goal.initial_amount_max, goal.pour_amount_min,
                goal.initial_amount_min, goal.min_angle, max(goal.skip, 1), goal.max_distance)

            def progress(done: int, total: int) -> None:
                if done == total or done % 25 == 0:
                    feedback.task_state = analysis.task_state('selecting', done, total)
                    self.show.publish_feedback(feedback)
            chosen = analysis.select(self.motions, selection, progress)
            color_map = rospy.get_param('~color_map', 'time')
            markers = motion_markers(chosen, color_map)
        except ValueError as err:
            # the final feedback says why: clients read the stage, listing 6.5 has no reason
            feedback.task_state = analysis.task_state(f'error: {err}', 0, 0)
            self.show.publish_feedback(feedback)
            rospy.logwarn('trajectory_server: /showTrajectory refused: %s', err)
            self.show.set_aborted(ShowTrajectoryResult(success=False), str(err))
            return
        if rospy.get_param('~view', 'line') == 'arrows':
            markers.markers += arrow_markers(chosen, int(rospy.get_param('~arrow_every', 3)))
        markers.markers += self.scene
        self.marker_pub.publish(markers)
        feedback.task_state = analysis.task_state('shown', len(chosen), len(chosen), chosen)
        self.show.publish_feedback(feedback)
        self.show.set_succeeded(ShowTrajectoryResult(success=True),
                                f'{len(chosen)} motions shown ({color_map})')


def safety_config() -> SafetyConfig:
    """The safety parameters (private, degrees where angles), read once."""
    d = SafetyConfig()
    config = SafetyConfig(
        max_glass_tilt=math.radians(param('max_glass_tilt', math.degrees(d.max_glass_tilt))),
        allow_invalid_motions=param('allow_invalid_motions', d.allow_invalid_motions),
        min_acceleration=param('min_acceleration', d.min_acceleration),
        min_velocity=param('min_velocity', d.min_velocity),
        release_height=param('release_height', d.release_height),
        release_tilt=math.radians(param('release_tilt', math.degrees(d.release_tilt))),
        smooth_max_poses=param('smooth_max_poses', d.smooth_max_poses),
        smooth_max_kernels=param('smooth_max_kernels', d.smooth_max_kernels),
        check_bottle_held=param('check_bottle_held', d.check_bottle_held),
        driver_timeout=param('driver_timeout', d.driver_timeout))
    for name in ('max_glass_tilt', 'min_acceleration', 'min_velocity', 'release_height',
                 'release_tilt', 'driver_timeout'):
        if not getattr(config, name) > 0:
            raise ValueError(f'~{name}: must be > 0, got {getattr(config, name)}')
    return config


def main() -> None:
    rospy.init_node('trajectory_server')
    try:
        TrajectoryServer()
    except (ValueError, TypeError, BagError) as err:
        rospy.logfatal('trajectory_server: %s', err)
        raise SystemExit(1) from err
    rospy.spin()
