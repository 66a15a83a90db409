"""Serves the web page (``web/``, with its npm packages in ``web/node_modules``) over HTTP.

``rosrun tams_pour web_page`` (``launch/web.launch``). Private parameters: address
(127.0.0.1), port (8000), root (the package's ``web`` folder, in the source or the install
space). The page connects to the bridge on its own host, port 9090, unless the address has
``?bridge=ws://host:port``.
"""
from __future__ import annotations

import os

import rospkg
import rospy

from ..ros.params import param


def web_root() -> str:
    return os.path.join(rospkg.RosPack().get_path('tams_pour'), 'web')


def main() -> None:
    import tornado.web

    from ..ros.event_loop import spin_event_loop
    rospy.init_node('web_page', disable_signals=True)
    address, port = param('address', '127.0.0.1'), param('port', 8000)
    root = param('root', '') or web_root()
    missing = [p for p in ('index.html', 'node_modules/roslib/build/roslib.min.js')
               if not os.path.exists(os.path.join(root, p))]
    if missing:
        rospy.logfatal('web_page: %s lacks %s (run make setup: it installs the npm packages)',
                       root, missing)
        raise SystemExit(1)
    app = tornado.web.Application([(r'/(.*)', tornado.web.StaticFileHandler,
                                    {'path': root, 'default_filename': 'index.html'})])
    try:
        app.listen(port, address)
    except OSError as err:
        rospy.logfatal('web_page: cannot listen on %s:%d: %s', address, port, err)
        raise SystemExit(1) from err
    rospy.loginfo('web_page: http://%s:%d/ serves %s', address, port, root)
    spin_event_loop()
