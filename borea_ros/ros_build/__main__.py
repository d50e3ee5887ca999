"""``python -m borea_ros.ros_build``: see :mod:`borea_ros.ros_build`."""

import sys

from borea_ros.ros_build import main

sys.exit(main())
