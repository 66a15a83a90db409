"""The trajectory server (thesis 6.8): the extracted motions behind services and an action.

Loads a bag of ``tams_pour/Trajectory`` (``~trajectories``) once and serves, in one node:

- ``/smooth`` (``tams_pour/Smooth``): kernel smoothing of a pose list (thesis 6.6);
- ``/showTrajectory`` (``tams_pour/ShowTrajectory`` action): the analyzer (6.2) selects
  motions by id or by properties, feedback ``task_state`` is JSON with the progress and the
  selectable list of matching motions, and the visualizer (6.3) shows them as markers.

- ``/tams_pour/motion`` (``tams_pour/GetMotion``): one motion's time, tilt, mouth speed and
  mouth poses, optionally smoothed, for plots (the web page);

- ``/pour`` (``tams_pour/Pour``), ``/pourHumanly`` (``tams_pour/PourHumanly``) and
  ``/gripperControl`` (``tams_pour/GripperControl``): the pourer (6.4, 6.7), see
  :mod:`tams_pour.ros.pour_service`;
- ``/pourAmount`` (``tams_pour/PourAmount`` action): a requested amount, closed loop on the
  glass scale (thesis ch. 4), see :mod:`tams_pour.ros.amount_service`;
- ``/serve`` (``tams_pour/Serve`` action, with ``~serve`` true: the cell's bottles stand in
  its rack): orders from the rack, each taken, poured and put back, see
  :mod:`tams_pour.ros.serve_service`;
- ``/tams_pour/zero_wrist`` (std_srvs/Trigger): zero the wrist's FT sensor through its driver,
  with the gripper empty and the arm still (:mod:`tams_pour.ros.wrist_zero`).

Parameters (private, read once into :class:`tams_pour.ros.server_config.ServerConfig`; the
service ``~reload`` (std_srvs/Trigger) reads them again, refusing bad values with the reason):
trajectories (bag path), marker_topic (``/tams_pour/markers``), color_map
(time|tilt|direction|initial|poured), view (line|arrows), arrow_every (3), lab_config (scene
markers of the recordings' lab); action_ns (the arm's
FollowJointTrajectory), gripper_service (``/gripper/control``), pouring_config (the
controller's YAML, ``config/pouring.yaml``), scale_topic (``/glass_scale/weight``),
wrench_topic (``/robotiq_ft_wrench``), ft_accessor (``/robotiq_ft_sensor_acc``, the FT
driver's zeroing for ``/tams_pour/zero_wrist``; '' none), pour_records (a folder: each
``/pourAmount`` pour's scale readings, the controller's cycles and the executed joint states
as ``.npz``, for the analysis of a pour that missed; '' off), learned (the database of
what every pour taught of the bottle and liquid, ``$ROS_HOME/tams_pour/learned.yaml``:
:mod:`tams_pour.control.learning`; '' no learning), glass_pose_frame (frame of
PourHumanly's glassPose, ``table_top``), planner/<name> (PourParameters: kernels, angle_step,
max_distance, min_tilt, min_plan_completion, point_skip, eef_step ...), cell_config,
bottles_config.

Safety (:class:`tams_pour.planning.safety.SafetyConfig`): max_glass_tilt (deg, 5),
allow_invalid_motions (false), min_acceleration (rad/s^2, 0.1), min_velocity (rad/s, 0.05),
release_height (m, 0.01), release_tilt (deg, 10), smooth_max_poses (20000),
smooth_max_kernels (200), check_bottle_held (true), driver_timeout (s, 1.5).
"""
from __future__ import annotations

import gc
import math
import threading

import actionlib
import numpy as np
import rospy
from std_srvs.srv import Trigger, TriggerResponse
from visualization_msgs.msg import MarkerArray

from tams_pour.msg import ShowTrajectoryAction, ShowTrajectoryFeedback, ShowTrajectoryResult
from tams_pour.srv import GetMotion, GetMotionResponse, Smooth, SmoothResponse

from ..cell.config import Cell
from ..cell.rack import load_rack
from ..errors import ConfigError
from ..lab.config import load_lab_setup
from ..motion import analysis
from ..motion.smoothing import smooth
from ..planning.safety import check_smooth_request
from ..ros.amount_service import AmountService
from ..ros.bag_io import BagError
from ..ros.markers import arrow_markers, motion_markers, scene_markers
from ..ros.motion_msgs import load_motions, motion_from_poses, poses_from_motion
from ..ros.params import load_cell_from_params
from ..ros.pour_service import PourService
from ..ros.serve_service import ServeService
from ..ros.server_config import ServerConfig, read_server_config


class TrajectoryServer:
    def __init__(self, cell: Cell, config: ServerConfig) -> None:
        self.config = config
        self._show_learned()          # before the action servers: a client may ask at once
        self.motions = load_motions(config.trajectories, rospy.logwarn)
        self.lock = threading.Lock()
        self.marker_pub = rospy.Publisher(config.marker_topic, MarkerArray, queue_size=2,
                                          latch=True)
        lab = load_lab_setup(config.lab_config or None)
        glass = lab.cell.glass
        self.scene = scene_markers(glass.frame, glass.outer_radius, glass.height,
                                   glass.bottom_thickness, table_z=-float(lab.table2glass[2, 3]),
                                   scale_xyz=lab.scale_in_glass)
        self.smooth_service = rospy.Service('/smooth', Smooth, self.on_smooth)
        self.motion_service = rospy.Service('/tams_pour/motion', GetMotion, self.on_motion)
        self.glass = glass
        self.show = actionlib.SimpleActionServer('/showTrajectory', ShowTrajectoryAction,
                                                 self.on_show, auto_start=False)
        self.show.start()
        self.pour = PourService(cell, self.motions, config)
        self.amount = AmountService(self.pour, self.motions, config)
        # the bartender's /serve where the cell's bottles stand in its rack (~serve)
        self.serve = (ServeService(self.pour, self.amount, config)
                      if rospy.get_param('~serve', False) and load_rack(cell).slots else None)
        self.reload_service = rospy.Service('~reload', Trigger, self.on_reload)
        rospy.loginfo('trajectory_server: %d motions from %s (%d valid)', len(self.motions),
                      config.trajectories, sum(m.meta.valid for m in self.motions))

    def on_reload(self, request) -> TriggerResponse:
        """Read the private parameters again (the explicit way to change them at run time);
        bad values are refused with the reason and the old ones kept."""
        try:
            config = read_server_config(self.pour.cell.liquid)
        except ConfigError as err:
            rospy.logwarn('trajectory_server: ~reload refused: %s', err)
            return TriggerResponse(success=False, message=f'refused: {err}')
        fixed = [name for name in ('trajectories', 'marker_topic', 'lab_config', 'action_ns',
                                   'gripper_service', 'scale_topic', 'wrench_topic')
                 if getattr(config, name) != getattr(self.config, name)]
        if fixed:
            return TriggerResponse(success=False, message=f'refused: {fixed} only take effect '
                                                          f'at start; restart the server')
        try:
            self.amount.set_config(config)      # first: its learned database may be unreadable
        except ConfigError as err:
            rospy.logwarn('trajectory_server: ~reload refused: %s', err)
            return TriggerResponse(success=False, message=f'refused: {err}')
        self.config = config
        self.pour.set_config(config)
        self._show_learned()
        rospy.loginfo('trajectory_server: parameters reloaded')
        return TriggerResponse(success=True, message='reloaded')

    def _show_learned(self) -> None:
        """``~learned`` says the database in use, for the tools that reset or read it
        (tune_pouring, pour_amount_batch --untuned): unset, it is this process's ROS home's."""
        rospy.set_param('~learned', self.config.learned)

    # -- /smooth ---------------------------------------------------------------------------------

    def on_smooth(self, request) -> SmoothResponse:
        try:
            check_smooth_request(len(request.inputPoses), int(request.kernels),
                                 self.config.safety)
            motion = motion_from_poses(request.inputPoses)
            result = smooth(motion, int(request.kernels))
        except ValueError as err:
            rospy.logwarn('trajectory_server: /smooth refused: %s', err)
            raise rospy.ServiceException(f'/smooth: {err}') from err
        return SmoothResponse(outputPoses=poses_from_motion(result.motion))

    # -- /tams_pour/motion ------------------------------------------------------------------------

    def on_motion(self, request) -> GetMotionResponse:
        try:
            if not 0 <= request.id < len(self.motions):
                raise ValueError(f'no motion {request.id} (there are {len(self.motions)})')
            check_smooth_request(len(self.motions[request.id]), int(request.kernels),
                                 self.config.safety)
            motion = self.motions[request.id]
            if request.kernels > 0:
                motion = smooth(motion, int(request.kernels)).motion
            if len(motion) < 2:
                raise ValueError(f'motion {request.id} has {len(motion)} poses')
        except ValueError as err:
            return GetMotionResponse(success=False, reason=f'/tams_pour/motion: {err}')
        t = motion.time - motion.time[0]
        speed = np.linalg.norm(motion.velocities(), axis=1)
        return GetMotionResponse(
            success=True, time=t.tolist(), tilt=np.degrees(motion.tilt()).tolist(),
            speed=speed.tolist(), poses=poses_from_motion(motion),
            glass_radius=self.glass.outer_radius, glass_height=self.glass.height)

    # -- /showTrajectory ---------------------------------------------------------------------------

    def on_show(self, goal) -> None:
        feedback = ShowTrajectoryFeedback()
        try:
            selection = analysis.Selection(
                tuple(goal.trajectory_ids), tuple(goal.configurationFilters), goal.filter,
                goal.pour_amount_max, goal.initial_amount_max, goal.pour_amount_min,
                goal.initial_amount_min, math.radians(goal.min_angle), max(goal.skip, 1),
                goal.max_distance)

            def progress(done: int, total: int) -> None:
                if done == total or done % 25 == 0:
                    feedback.task_state = analysis.task_state('selecting', done, total)
                    self.show.publish_feedback(feedback)
            chosen = analysis.select(self.motions, selection, progress)
            config = self.config
            markers = motion_markers(chosen, config.color_map)
        except ValueError as err:
            # the final feedback says why: clients read the stage, listing 6.5 has no reason
            feedback.task_state = analysis.task_state(f'error: {err}', 0, 0)
            self.show.publish_feedback(feedback)
            rospy.logwarn('trajectory_server: /showTrajectory refused: %s', err)
            self.show.set_aborted(ShowTrajectoryResult(success=False), str(err))
            return
        if config.view == 'arrows':
            markers.markers += arrow_markers(chosen, config.arrow_every)
        markers.markers += self.scene
        self.marker_pub.publish(markers)
        feedback.task_state = analysis.task_state('shown', len(chosen), len(chosen), chosen)
        self.show.publish_feedback(feedback)
        self.show.set_succeeded(ShowTrajectoryResult(success=True),
                                f'{len(chosen)} motions shown ({config.color_map})')


def main() -> None:
    rospy.init_node('trajectory_server')
    try:
        cell = load_cell_from_params()
        TrajectoryServer(cell, read_server_config(cell.liquid))
    except (ValueError, BagError) as err:
        rospy.logfatal('trajectory_server: %s', err)
        raise SystemExit(1) from err
    # what is loaded stays: the collector no longer scans it (a full collection walks the
    # whole heap; /pourAmount also pauses collection while the arm pours)
    gc.collect()
    gc.freeze()
    rospy.spin()
