"""The extractor node (thesis 6.1): the ``extract`` tool with private parameters and rviz.

Parameters (private, as the CLI flags): bag_folder, bags (list of names/globs), out_bag,
csv_folder, bottle_weight (kg), x_limit (m), y_toggle (m), min_tilt (deg),
max_weight_diff (kg), min_weight_repetition, show_whole_bag, summary_json, pose_topic,
weight_topic, weight_unit, glass_calibration, allow_nan, overwrite (replace a CSV folder that
is not empty); show (bool, default true: markers on
``/tams_pour/markers``), show_delay (s per motion when showing one by one), color_map
(time or tilt). ``launch/extract.launch`` loads them from ``config/extractor.yaml``.
"""
from __future__ import annotations

from dataclasses import fields
from typing import Any

import rospy

from ..ros.extraction_run import ExtractorConfig, check_outputs, run_extraction
from ..ros.motion_show import MotionShow
from ..ros.params import param


def main() -> None:
    rospy.init_node('extractor')
    values: dict[str, Any] = {}
    for f in fields(ExtractorConfig):
        default = getattr(ExtractorConfig(), f.name)
        value = param(f.name, list(default) if isinstance(default, tuple) else default)
        values[f.name] = tuple(value) if isinstance(value, list) else value
    try:
        config = ExtractorConfig(**values)
        config.params()
        if config.out_bag or config.csv_folder or config.summary_json:
            check_outputs(config, param('overwrite', False))
    except (TypeError, ValueError) as err:
        rospy.logfatal('extractor: bad parameters: %s', err)
        raise SystemExit(1) from err
    show = None
    if param('show', True):
        show = MotionShow(config.show_whole_bag, param('show_delay', 1.0),
                          param('color_map', 'time'))
    run = run_extraction(config, rospy.loginfo, show)
    for error in run.errors:
        rospy.logerr('extractor: %s', error)
    rospy.loginfo('extractor: %s', run.stats.line() if run.stats else 'nothing extracted')
    if show and not rospy.is_shutdown() and param('keep_alive', False):
        rospy.spin()
