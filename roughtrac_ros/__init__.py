"""roughtrac: rough-terrain tractive efficiency (ROS 2 Jazzy package).

The physics lives in :mod:`roughtrac_ros.model` and never imports ROS.
"""

__version__ = "0.1.0"
